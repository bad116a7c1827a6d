# Table 2 of the paper as printed (Topt 33, Tmin 24, Tmax 40), DO thresholds corrected.
preset: paper
overrides: {}
