"""The jump's variables by name: the one place where their order is written down.

Every other module reads positions from here (``X["theta1"]``, ``X.joint_rates``, ``Z["stance"].forces``);
no integer index into x, q or z stands anywhere else.

* generalised coordinates (paper eq. 28) ``q = [x_G, z_G, phi, theta1, theta2]``: the model's CoG, the
  body angle, the hip and the knee angle;
* state ``x = [q, dq]`` (10);
* controls ``u = [tau1, tau2]``: the actuator torques at the hip and knee;
* algebraic variables per phase ``z = [ddq (5), f]`` with the constraint forces ``f`` of eq. (29):
  stance ``[f_x, f_z, f_guide]`` (toe and guide), flight ``[f_guide]``.

A :class:`Names` maps each name to its index and offers named slices; it is also iterable and has a
length, so ``len(X)`` is the state dimension.
"""

from __future__ import annotations

PHASES = ("stance", "flight")
JOINTS = ("theta1", "theta2")
Q_NAMES = ("x_G", "z_G", "phi") + JOINTS
DQ_NAMES = tuple(f"d{n}" for n in Q_NAMES)
STATE_NAMES = Q_NAMES + DQ_NAMES
CONTROL_NAMES = ("tau1", "tau2")
ACCELERATION_NAMES = tuple(f"dd{n}" for n in Q_NAMES)
#: rows of the constraint force f: stance [f_x, f_z, f_guide], flight [f_guide]
FORCE_NAMES = {"stance": ("f_x", "f_z", "f_guide"), "flight": ("f_guide",)}
#: every force a trajectory reports, whichever phase (flight has f_x = f_z = 0)
ALL_FORCE_NAMES = FORCE_NAMES["stance"]


class Names:
    """Names in order, with ``names["x"]`` -> index and ``names.slice("a", "b")`` -> slice a..b."""

    def __init__(self, names, **groups):
        self.names = tuple(names)
        self._index = {n: i for i, n in enumerate(self.names)}
        for key, (first, last) in groups.items():
            setattr(self, key, self.slice(first, last))

    def __getitem__(self, name: str) -> int:
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"{name!r} is not one of {', '.join(self.names)}") from None

    def __contains__(self, name) -> bool:
        return name in self._index

    def __iter__(self):
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)

    def slice(self, first: str, last: str) -> slice:
        """The names from ``first`` to ``last``, both included."""
        return slice(self[first], self[last] + 1)

    def indices(self, names) -> list[int]:
        return [self[n] for n in names]


#: q alone (arrays of generalised coordinates, e.g. a trajectory's ``q`` column block)
Q = Names(Q_NAMES, joints=("theta1", "theta2"), cog=("x_G", "z_G"))
#: the state x = [q, dq]
X = Names(STATE_NAMES, q=("x_G", "theta2"), dq=("dx_G", "dtheta2"), joints=("theta1", "theta2"),
          joint_rates=("dtheta1", "dtheta2"))
U = Names(CONTROL_NAMES)
#: the algebraic variables z = [ddq, f] of each phase
Z = {ph: Names(ACCELERATION_NAMES + FORCE_NAMES[ph], ddq=("ddx_G", "ddtheta2"),
               forces=(FORCE_NAMES[ph][0], FORCE_NAMES[ph][-1])) for ph in PHASES}
#: forces as a trajectory reports them, [f_x, f_z, f_guide] in both phases
F = Names(ALL_FORCE_NAMES)
#: the joint-rate rows of x that the collocation defects integrate (coordinate partitioning): in
#: stance the joints alone; in flight every coordinate but x_G, which the guide constraint fixes
DIFFERENTIAL = {"stance": X.indices(JOINTS + tuple(f"d{j}" for j in JOINTS)),
                "flight": [i for i, n in enumerate(STATE_NAMES) if n not in ("x_G", "dx_G")]}
