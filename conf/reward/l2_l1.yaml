kind: l2_l1
lam: 0.5                   # feed penalty lambda (Table 1)
timing: current            # tracking error at the state's weight (paper eq. 8) or "next" (after the step)
