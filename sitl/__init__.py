"""Simulated PixHawk boat and NMEA sonar, reachable only over MAVLink and serial."""
