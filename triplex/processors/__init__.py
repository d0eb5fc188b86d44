"""Plane 2: the processors' 12-bit words, parity equations (eq. 12-18) and majority voting."""
