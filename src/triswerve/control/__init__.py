"""Trackers: LTV-MPC, dynamic-horizon MPC, QP backends and the horizon law."""
