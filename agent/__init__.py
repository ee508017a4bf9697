"""Flotilla boat agent (runs on each boat's Raspberry Pi)."""
