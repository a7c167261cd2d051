"""Plants (kinematic, actuated, MuJoCo), sensors and the closed-loop runner."""
