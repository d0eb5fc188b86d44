"""Plane 1: sensor FDI (Kalman filters, GLR tests, the three-sensor monitor and its analytical
fourth sensor)."""
