"""Footprint-aware planning: maps, collision and clearance, SE(2) A*, triangulation, smoothing."""
