"""The robot: the leg's symbolic dynamics (stance, flight, spring, stops), the motor envelope, the design
quantities applied to a config, the layout (names of states, controls, forces), statics. Imports: config.
"""

from jumpopt.robot.model import Robot

__all__ = ["Robot"]
