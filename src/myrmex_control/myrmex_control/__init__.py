"""Myrmex control: IMU fusion, gait and leg trajectory planning, whole-body posture control."""
