"""Frozen descriptions of a robot: D-H rows, link inertias, payload, drives and friction.

Everything here is in SI units on the joint side (metres, radians, kilograms, N m) unless a name
says ``motor``. The robot file may use millimetres and degrees (see ``docs/robot-files.md``); the
loader converts before these objects are built.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import numpy as np

from ._friction import stribeck_columns

__all__ = [
    "DHJoint",
    "LinkInertia",
    "Payload",
    "Drives",
    "Friction",
    "KinematicDescription",
    "frozen_array",
]


def frozen_array(x, n: int | None = None) -> np.ndarray:
    """Return a read-only float copy of ``x`` (broadcast to ``(n,)`` when ``n`` is given)."""
    a = np.array(x, dtype=float)
    if n is not None:
        a = np.broadcast_to(a, (n,)).copy()
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class DHJoint:
    """One revolute joint of a Denavit-Hartenberg table.

    For ``convention="mdh"`` (Craig) the row holds ``alpha_{i-1}``, ``a_{i-1}``, ``d_i`` and the
    joint placement relative to the parent frame is ``Rx(alpha) Tx(a) Tz(d) Rz(theta_offset + q)``.
    For ``convention="dh"`` (standard) the frame ``i`` is
    ``frame_{i-1} Rz(theta_offset + q) Tz(d) Tx(a) Rx(alpha)``.

    Attributes
    ----------
    a : float
        Link length [m].
    alpha : float
        Link twist [rad].
    d : float
        Link offset [m].
    theta_offset : float
        Constant added to the joint coordinate [rad]: ``theta_i = q_i + theta_offset``.
    q_min, q_max : float
        Joint limits [rad].
    qd_max : float
        Speed limit [rad/s].
    """

    a: float
    alpha: float
    d: float
    theta_offset: float = 0.0
    q_min: float = -np.pi
    q_max: float = np.pi
    qd_max: float = np.inf


@dataclass(frozen=True)
class LinkInertia:
    """Inertial parameters of one link, expressed in the link's own D-H frame.

    Attributes
    ----------
    mass : float
        Mass [kg].
    com : numpy.ndarray
        Centre of mass ``(3,)`` [m] in the link frame.
    inertia : numpy.ndarray
        ``(3, 3)`` inertia tensor about the centre of mass, link-frame axes [kg m^2].
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    @staticmethod
    def from_six(mass, com, six) -> "LinkInertia":
        """Build from ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` (about the COM) [kg m^2]."""
        ixx, iyy, izz, ixy, ixz, iyz = (float(v) for v in six)
        inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        return LinkInertia(float(mass), frozen_array(com), frozen_array(inertia))


@dataclass(frozen=True)
class Payload:
    """A load carried at the flange.

    Attributes
    ----------
    mass : float
        Mass [kg].
    com : numpy.ndarray
        Centre of mass ``(3,)`` [m] in the flange frame (the frame of the last joint: D-H frame n,
        or for a URDF the frame of the joint that carries the tool frame).
    inertia : numpy.ndarray
        ``(3, 3)`` inertia about its centre of mass [kg m^2] (zero for a point mass).
    """

    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: frozen_array([0.0, 0.0, 0.0]))
    inertia: np.ndarray = field(default_factory=lambda: frozen_array(np.zeros((3, 3))))


@dataclass(frozen=True)
class Drives:
    """Electromechanical data of the joint drives (Table 2 of the paper and assumptions).

    Every field is an ``(n,)`` float array (``J_extra`` and ``i_rated`` may be given as ``None``:
    zeros, and ``i_peak / 3``).

    Attributes
    ----------
    k_m : numpy.ndarray
        Motor torque constant [N m/A] (q-axis current to motor torque).
    eta : numpy.ndarray
        Gear ratio [-], ``q_motor = eta * q``.
    J_m : numpy.ndarray
        Rotor (plus gear input) inertia [kg m^2], motor side.
    i_peak : numpy.ndarray
        Peak (saturation) current [A].
    current_bandwidth : numpy.ndarray
        Bandwidth of the closed current loop [rad/s].
    encoder_counts : numpy.ndarray
        Encoder counts per motor revolution [-].
    gear_stiffness : numpy.ndarray
        Gear torsional stiffness [N m/rad], joint side; ``inf`` means rigid.
    gear_damping : numpy.ndarray
        Gear torsional damping [N m s/rad], joint side.
    J_extra : numpy.ndarray
        Inertia the motor drives besides ``J_m`` [kg m^2], motor side (reducer input stage,
        brake): part of the plant's rotor inertia ``eta^2 (J_m + J_extra)``, never of the
        controller's ``b0`` (Eq. 13 reads ``J_m``). Default zeros.
    i_rated : numpy.ndarray
        Rated (continuous) current [A]; default ``i_peak / 3``.
    """

    k_m: np.ndarray
    eta: np.ndarray
    J_m: np.ndarray
    i_peak: np.ndarray
    current_bandwidth: np.ndarray
    encoder_counts: np.ndarray
    gear_stiffness: np.ndarray
    gear_damping: np.ndarray
    J_extra: np.ndarray | None = None
    i_rated: np.ndarray | None = None

    def __post_init__(self):
        if self.J_extra is None:
            object.__setattr__(self, "J_extra", np.zeros(np.asarray(self.J_m).shape))
        if self.i_rated is None:
            object.__setattr__(self, "i_rated", np.asarray(self.i_peak, dtype=float) / 3.0)
        n = None
        for f in fields(self):
            a = np.asarray(getattr(self, f.name), dtype=float)
            n = a.shape[0] if n is None else n
            object.__setattr__(self, f.name, frozen_array(a, n))
        object.__setattr__(self, "_armature", frozen_array(self.eta**2 * (self.J_m + self.J_extra)))

    @property
    def n(self) -> int:
        """Number of drives."""
        return self.k_m.shape[0]

    @property
    def armature(self) -> np.ndarray:
        """Reflected rotor inertia ``eta**2 * (J_m + J_extra)`` [kg m^2], joint side, ``(n,)``:
        what the motor drives besides the links (the controller's ``b0`` reads ``J_m`` alone)."""
        return self._armature

    @property
    def rigid(self) -> np.ndarray:
        """Boolean ``(n,)``: True where the gear is rigid (``gear_stiffness`` is infinite)."""
        return ~np.isfinite(self.gear_stiffness)

    def replace(self, **changes) -> "Drives":
        """Return a copy with some fields replaced."""
        return replace(self, **changes)


@dataclass(frozen=True)
class Friction:
    """Smooth Coulomb-Stribeck-viscous friction, one set of ``(n,)`` parameters per joint.

    ``F(v) = [Fc + (Fs - Fc) exp(-(v/vs)^2)] tanh(v/v_eps) + Fv v`` (the ``F`` of Eq. 4), evaluated
    by the one compiled law :func:`adrcarm.robot._friction.stribeck`.

    Attributes
    ----------
    coulomb : numpy.ndarray
        ``Fc`` [N m].
    viscous : numpy.ndarray
        ``Fv`` [N m s/rad].
    static : numpy.ndarray
        ``Fs`` [N m] (breakaway level, ``>= 0``).
    stribeck_velocity : numpy.ndarray
        ``vs`` [rad/s] (``> 0``).
    smoothing_velocity : float
        ``v_eps`` [rad/s], the tanh regularisation (``> 0``).
    """

    coulomb: np.ndarray
    viscous: np.ndarray
    static: np.ndarray
    stribeck_velocity: np.ndarray
    smoothing_velocity: float = 1e-3

    def __post_init__(self):
        n = np.asarray(self.coulomb, dtype=float).reshape(-1).shape[0]
        for name in ("coulomb", "viscous", "static", "stribeck_velocity"):
            object.__setattr__(self, name, frozen_array(getattr(self, name), n))
        object.__setattr__(self, "smoothing_velocity", float(self.smoothing_velocity))
        object.__setattr__(self, "_ds", frozen_array(self.static - self.coulomb))
        object.__setattr__(self, "_inv_vs", frozen_array(1.0 / self.stribeck_velocity))
        object.__setattr__(self, "_inv_eps", frozen_array(1.0 / self.smoothing_velocity, n))

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.coulomb.shape[0]

    @staticmethod
    def zero(n: int, smoothing_velocity: float = 1e-3) -> "Friction":
        """No friction on ``n`` joints."""
        z = np.zeros(n)
        return Friction(z, z, z, np.ones(n), smoothing_velocity)

    def _evaluate(self, v):
        """``(F, dF/dv)`` of the compiled Stribeck law (:func:`adrcarm.robot._friction.stribeck`)."""
        v = np.asarray(v, dtype=float)
        shape = np.broadcast_shapes(v.shape, (self.n,))
        vv = np.ascontiguousarray(np.broadcast_to(v, shape)).reshape(-1, self.n)
        F = np.empty_like(vv)
        D = np.empty_like(vv)
        stribeck_columns(vv, self.coulomb, self._ds, self._inv_vs, self._inv_eps, self.viscous, F, D)
        return F.reshape(shape), D.reshape(shape)

    def torque(self, v) -> np.ndarray:
        """Friction torque ``F(v)`` [N m] at speed ``v`` [rad/s], ``(n,)`` (or broadcast ``(N, n)``)."""
        return self._evaluate(v)[0]

    def derivative(self, v) -> np.ndarray:
        """``dF/dv`` [N m s/rad] at speed ``v`` [rad/s] (for implicit integration)."""
        return self._evaluate(v)[1]

    def scaled(self, s) -> "Friction":
        """Return a copy with ``coulomb``, ``viscous`` and ``static`` multiplied by ``s``."""
        s = np.asarray(s, dtype=float)
        return Friction(
            self.coulomb * s, self.viscous * s, self.static * s, self.stribeck_velocity,
            self.smoothing_velocity,
        )


@dataclass(frozen=True)
class KinematicDescription:
    """The D-H table of a serial 6R (or nR) arm plus base and tool transforms.

    Attributes
    ----------
    convention : str
        ``"mdh"`` (Craig) or ``"dh"`` (standard).
    joints : tuple of DHJoint
        One revolute joint per row.
    base : numpy.ndarray
        ``(4, 4)`` pose of D-H frame 0 in the robot's reference frame (the frame of ``fk``).
    tool : numpy.ndarray
        ``(4, 4)`` pose of the tool point in the flange frame (D-H frame n).
    """

    convention: str
    joints: tuple
    base: np.ndarray
    tool: np.ndarray
