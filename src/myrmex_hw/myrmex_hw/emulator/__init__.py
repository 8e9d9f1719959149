"""Servo-bus and IMU-board emulators on pseudo-terminals, with wire timing and faults."""
