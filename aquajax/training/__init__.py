"""Training: the compiled batched trainer (``train``), the loop that runs it in chunks with
progress, checkpoints, resume and stops (``runner``), the saved state (``checkpoint``) and
where runs are placed (``devices``)."""
