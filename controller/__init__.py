"""Robot limits, ruckig time-parameterisation and the differential-drive tracking law (no pybullet)."""
