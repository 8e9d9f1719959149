"""Whole-body kinematic model of the Myrmex hexapod."""
