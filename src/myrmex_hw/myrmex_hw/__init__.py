"""Myrmex hardware: servo-bus codecs and transports, IMU-board protocol, their nodes and emulators."""
