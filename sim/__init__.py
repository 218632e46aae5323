"""PyBullet world, robot, execution loop, rerun logging, the CLI and the experiment runner."""
