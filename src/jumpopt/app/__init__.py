"""The application: the CLI and each command (solve, statics, baseline, track, mujoco, compare, design,
sweep, report), result folders, atomic files, exit statuses. May import every other wing; none imports it.
"""
