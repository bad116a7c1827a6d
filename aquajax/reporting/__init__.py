"""What a run writes and reads back: metric files and schedules (``io``), figures (``plots``),
provenance, and the paper-style report (``report``)."""
