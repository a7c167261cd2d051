"""Robot model: parameters, kinematics and module command logic."""
