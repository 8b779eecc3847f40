"""The :class:`Robot`: kinematics and joint-side dynamics with armature and friction.

Dynamics convention (the contract of ``docs/architecture.md``)::

    tau = (M(q) + diag(eta^2 J_m)) qdd + C(q, qd) qd + g(q) + F_joint(qd) + eta F_motor(eta qd)

``M``, ``C qd`` and ``g`` come from Pinocchio (links + payload); the robot adds the reflected rotor
inertia (armature) and the joint- and motor-side friction itself, in every function.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Sequence

import numpy as np
import pinocchio as pin

from ..errors import ConfigError
from .description import Drives, Friction, KinematicDescription, Payload, frozen_array
from ._friction import friction_pair, friction_table
from .model import add_payload

__all__ = ["Robot"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Robot:
    """A serial robot arm: description, Pinocchio model, kinematics and dynamics.

    Build it with :func:`adrcarm.load_robot`; the constructor is for loaders.

    Attributes
    ----------
    name : str
        Robot name.
    n : int
        Number of joints.
    source : str
        File the robot was read from.
    model, data : pinocchio.Model, pinocchio.Data
        Links + payload only (no armature, no friction). ``data`` is reused by every method.
    tool_frame_id : int
        Pinocchio frame id of the tool point.
    drives : Drives
        Drive data; ``drives.armature = eta**2 * J_m`` [kg m^2].
    friction_joint : Friction
        Joint-side friction [N m] as a function of joint speed [rad/s].
    friction_motor : Friction
        Motor-side friction [N m at the motor shaft] as a function of motor speed [rad/s].
    q_home, q_min, q_max, qd_max : numpy.ndarray
        Home posture, joint limits [rad] and speed limits [rad/s], ``(n,)``.
    payload : Payload
        The load at the flange (already inside ``model``).
    kinematics : KinematicDescription or None
        The D-H table (None for a URDF robot).
    links : tuple of LinkInertia or None
        Link inertias of a D-H robot, in D-H frames.
    """

    def __init__(
        self,
        *,
        name: str,
        source: str,
        link_model: pin.Model,
        payload: Payload,
        flange_joint: int,
        flange_placement: pin.SE3,
        tool_frame: str,
        drives: Drives,
        friction_joint: Friction,
        friction_motor: Friction,
        q_home,
        q_min,
        q_max,
        qd_max,
        kinematics: KinematicDescription | None = None,
        links: tuple | None = None,
    ):
        self.name = name
        self.source = str(source)
        self._link_model = link_model
        self.payload = payload
        self._flange_joint = int(flange_joint)
        self._flange_placement = flange_placement
        self._tool_frame = tool_frame
        self.model = add_payload(link_model, payload, flange_joint, flange_placement)
        self.data = self.model.createData()
        self.n = int(self.model.nv)
        if not self.model.existFrame(tool_frame):
            raise ConfigError(source, "tool_frame", tool_frame,
                              "a frame of the model (" + ", ".join(
                                  f.name for f in self.model.frames) + ")")
        self.tool_frame_id = int(self.model.getFrameId(tool_frame))
        self.drives = drives
        self.friction_joint = friction_joint
        self.friction_motor = friction_motor
        self.q_home = frozen_array(q_home)
        self.q_min = frozen_array(q_min)
        self.q_max = frozen_array(q_max)
        self.qd_max = frozen_array(qd_max)
        self.kinematics = kinematics
        self.links = links
        self._armature = np.array(drives.armature)
        self._eta = np.array(drives.eta)
        self._zero = np.zeros(self.n)
        self._ik_solver = None
        # a twin model with the armature, for pin.aba (forward dynamics); self.model has none
        self._model_arm = pin.Model(self.model)
        self._model_arm.armature = self._armature.copy()
        self._data_arm = self._model_arm.createData()
        # joint + reflected motor friction: one compiled pass over 2n entries (robot/_friction.py)
        self._fr_table = friction_table(friction_joint, friction_motor, self._eta)
        self._fr_v = np.empty(2 * self.n)
        self._fr_F = np.empty(2 * self.n)
        self._fr_D = np.empty(2 * self.n)
        self.flange_frame_id = int(self.model.getFrameId("flange")) if \
            self.model.existFrame("flange") else self.tool_frame_id

    # ------------------------------------------------------------------ helpers
    def __repr__(self) -> str:
        return f"Robot({self.name!r}, n={self.n}, source={self.source!r})"

    def frame_id(self, frame=None) -> int:
        """Pinocchio frame id of ``frame`` (None: the tool; a name; or an id)."""
        if frame is None:
            return self.tool_frame_id
        if isinstance(frame, (int, np.integer)):
            return int(frame)
        if not self.model.existFrame(frame):
            raise KeyError(f"{self.name}: no frame {frame!r}; frames: "
                           + ", ".join(f.name for f in self.model.frames))
        return int(self.model.getFrameId(frame))

    @property
    def armature(self) -> np.ndarray:
        """Reflected rotor inertia ``eta**2 J_m`` [kg m^2], ``(n,)``."""
        return self.drives.armature

    # ------------------------------------------------------------------ kinematics
    def fk(self, q, frame=None) -> np.ndarray:
        """Forward kinematics.

        Parameters
        ----------
        q : array_like, (n,)
            Joint angles [rad].
        frame : None, str or int
            Frame (default: the tool point, tool transform included).

        Returns
        -------
        numpy.ndarray, (4, 4)
            Pose of the frame in the robot's reference frame (base transform included) [m].
        """
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return pin.updateFramePlacement(self.model, self.data, fid).homogeneous

    def jacobian(self, q, frame=None) -> np.ndarray:
        """Geometric Jacobian ``(6, n)``, rows ``[v; w]`` of the frame origin, base axes.

        ``v`` [m/s per rad/s], ``w`` [rad/s per rad/s].
        """
        fid = self.frame_id(frame)
        return pin.computeFrameJacobian(self.model, self.data, np.asarray(q, dtype=float), fid,
                                        _LWA)

    def jacobian_dot_qd(self, q, qd, frame=None) -> np.ndarray:
        """Classical acceleration bias ``Jdot(q, qd) qd`` ``(6,)`` of the frame origin, base axes.

        So that ``[a; alpha] = J qdd + jacobian_dot_qd(q, qd)`` [m/s^2; rad/s^2].
        """
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float),
                              np.asarray(qd, dtype=float), self._zero)
        return pin.getFrameClassicalAcceleration(self.model, self.data, fid, _LWA).vector

    def _solver(self):
        if self._ik_solver is None:
            from .kinematics import make_ik_solver

            self._ik_solver = make_ik_solver(self)
        return self._ik_solver

    def ik(self, T, seed=None) -> np.ndarray:
        """Inverse kinematics: the valid solution nearest ``seed`` (default ``q_home``).

        Parameters
        ----------
        T : array_like, (4, 4)
            Tool pose in the reference frame [m].
        seed : array_like, (n,), optional
            Joint angles [rad] to stay close to (the previous point of a path).

        Raises
        ------
        KinematicsError
            The pose is out of reach, singular, or every solution violates a joint limit.
        """
        seed = self.q_home if seed is None else np.asarray(seed, dtype=float)
        return self._solver().ik(np.asarray(T, dtype=float), seed)

    def ik_all(self, T) -> list:
        """All valid inverse-kinematics solutions of the tool pose ``T`` (up to 8 for PUMA-type)."""
        return self._solver().ik_all(np.asarray(T, dtype=float))

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia ``M(q) + diag(eta^2 J_m)`` [kg m^2], ``(n, n)``."""
        M = pin.crba(self.model, self.data, np.asarray(q, dtype=float))
        M = np.triu(M) + np.triu(M, 1).T
        M[np.diag_indices(self.n)] += self._armature
        return M

    def gravity(self, q) -> np.ndarray:
        """Gravity torque ``g(q)`` [N m], ``(n,)`` (the torque that holds the arm still)."""
        return pin.computeGeneralizedGravity(self.model, self.data,
                                             np.asarray(q, dtype=float)).copy()

    def coriolis(self, q, qd) -> np.ndarray:
        """Coriolis and centrifugal torque ``C(q, qd) qd`` [N m], ``(n,)``."""
        q = np.asarray(q, dtype=float)
        return pin.rnea(self.model, self.data, q, np.asarray(qd, dtype=float), self._zero) - \
            pin.computeGeneralizedGravity(self.model, self.data, q)

    def _friction_pair(self, qd):
        n, v = self.n, self._fr_v
        v[:n] = qd
        v[n:] = qd
        friction_pair(v, self._fr_table, self._fr_F, self._fr_D)
        return self._fr_F, self._fr_D

    def friction(self, qd) -> np.ndarray:
        """Total friction at the joint ``F_joint(qd) + eta F_motor(eta qd)`` [N m], ``(n,)``."""
        F, _ = self._friction_pair(qd)
        return F[: self.n] + F[self.n:]

    def friction_derivative(self, qd) -> np.ndarray:
        """``d friction / d qd`` [N m s/rad], ``(n,)``."""
        _, D = self._friction_pair(qd)
        return D[: self.n] + D[self.n:]

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """Joint torque [N m] for ``(q, qd, qdd)``.

        ``tau = (M + armature) qdd + C qd + g + F_joint(qd) + eta F_motor(eta qd)``.
        """
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        qdd = np.asarray(qdd, dtype=float)
        return pin.rnea(self.model, self.data, q, qd, qdd) + self._armature * qdd + \
            self.friction(qd)

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """Joint acceleration [rad/s^2], the exact inverse of :meth:`inverse_dynamics`."""
        qd = np.asarray(qd, dtype=float)
        return pin.aba(self._model_arm, self._data_arm, np.asarray(q, dtype=float), qd,
                       np.asarray(tau, dtype=float) - self.friction(qd)).copy()

    # ------------------------------------------------------------------ variants
    def with_changes(
        self,
        *,
        mass_scale=1.0,
        inertia_scale=1.0,
        friction_scale=1.0,
        J_m_scale=1.0,
        payload_mass: float | None = None,
        payload_com: Sequence[float] | None = None,
        gear_stiffness_scale=1.0,
    ) -> "Robot":
        """A copy with changed dynamic parameters (e.g. the controller's nominal model).

        Parameters
        ----------
        mass_scale : float or (n,) array
            Factor on each link mass (COM position and rotational inertia about the COM kept).
        inertia_scale : float or (n,) array
            Factor on each link's rotational inertia about its COM.
        friction_scale : float or (n,) array
            Factor on Coulomb, static and viscous friction, joint and motor side.
        J_m_scale : float or (n,) array
            Factor on the rotor inertias ``J_m``.
        payload_mass : float, optional
            New payload mass [kg] (default: unchanged).
        payload_com : (3,) array, optional
            New payload COM [m] in the flange frame (default: unchanged).
        gear_stiffness_scale : float or (n,) array
            Factor on the gear stiffnesses (a rigid gear, ``inf``, stays rigid).

        Returns
        -------
        Robot
            A new robot; ``self`` is not modified.
        """
        n = self.n
        ms = np.broadcast_to(np.asarray(mass_scale, dtype=float), (n,))
        isc = np.broadcast_to(np.asarray(inertia_scale, dtype=float), (n,))
        fs = np.broadcast_to(np.asarray(friction_scale, dtype=float), (n,))
        js = np.broadcast_to(np.asarray(J_m_scale, dtype=float), (n,))
        ks = np.broadcast_to(np.asarray(gear_stiffness_scale, dtype=float), (n,))
        if np.any(ms < 0) or np.any(isc < 0) or np.any(fs < 0) or np.any(js < 0) or np.any(ks <= 0):
            raise ValueError("with_changes: scales must be >= 0 (gear_stiffness_scale > 0)")
        link_model = pin.Model(self._link_model)
        for k in range(n):
            jid = k + 1
            I = link_model.inertias[jid]
            link_model.inertias[jid] = pin.Inertia(I.mass * ms[k], I.lever.copy(),
                                                   I.inertia * isc[k])
        links = self.links
        if links is not None:
            links = tuple(replace(l, mass=l.mass * ms[k], inertia=frozen_array(l.inertia * isc[k]))
                          for k, l in enumerate(links))
        payload = self.payload
        if payload_mass is not None:
            if payload_mass < 0:
                raise ValueError(f"with_changes: payload_mass = {payload_mass} must be >= 0")
            payload = replace(payload, mass=float(payload_mass))
        if payload_com is not None:
            payload = replace(payload, com=frozen_array(np.asarray(payload_com, dtype=float)
                                                        .reshape(3)))
        drives = self.drives.replace(J_m=self.drives.J_m * js)
        if np.any(ks != 1.0):
            drives = drives.replace(gear_stiffness=self.drives.gear_stiffness * ks)
        return Robot(
            name=self.name, source=self.source, link_model=link_model, payload=payload,
            flange_joint=self._flange_joint, flange_placement=self._flange_placement,
            tool_frame=self._tool_frame, drives=drives,
            friction_joint=self.friction_joint.scaled(fs),
            friction_motor=self.friction_motor.scaled(fs),
            q_home=self.q_home, q_min=self.q_min, q_max=self.q_max, qd_max=self.qd_max,
            kinematics=self.kinematics, links=links,
        )
