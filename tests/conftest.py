"""Shared fixtures: small, fast settings."""

import os

# Two host devices: every train.fit in the suite runs sharded (train.sharded), as on this 2-core machine.
os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2")
