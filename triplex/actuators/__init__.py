"""Plane 3: the triplex servovalve with mid-value select and lane monitor."""
