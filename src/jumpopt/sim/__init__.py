"""Simulation: the event-driven simulator, the tracking controller of eq. (26), mismatch draws, tracking
trials, the MuJoCo scene and runner. Imports: robot, config.
"""
