"""Myrmex hardware: servo-bus codecs, transports, IMU-board protocol, nodes and emulators."""
