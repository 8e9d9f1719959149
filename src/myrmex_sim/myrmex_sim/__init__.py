"""Myrmex simulator: pybullet world, servo, IMU and bus models, test rigs and terrains."""
