"""The paper's experiments and parameter sweeps."""
