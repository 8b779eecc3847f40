"""The :class:`Robot`: kinematics and joint-side dynamics with armature and friction.

Dynamics convention (the contract of ``docs/architecture.md``)::

    tau = (M(q) + diag(eta^2 J_m)) qdd + C(q, qd) qd + g(q) + F_joint(qd) + eta F_motor(eta qd)

``M``, ``C qd`` and ``g`` come from Pinocchio (links + payload); the robot adds the reflected rotor
inertia (armature) and the joint- and motor-side friction itself, in every function.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Sequence

import numpy as np
import pinocchio as pin

from ..errors import ConfigError, KinematicsError
from .description import Drives, Friction, KinematicDescription, Payload, frozen_array
from ._friction import friction_pair, friction_table, stribeck_columns
from .build import add_payload
from .plausibility import BOUNDS, Plausibility

__all__ = ["Robot"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_isfinite = math.isfinite
_ndarray = np.ndarray

#: The finiteness test below is one Python ``sum`` of the entries (0.2 us for six: cheaper than
#: ``np.isfinite(x).all()`` and a dot product, and it cannot warn): NaN or inf anywhere makes the
#: sum non-finite. It may also refuse finite entries whose sum overflows (|x| near 1e308 / n); a
#: joint angle, speed or torque beyond this is never meant.
_HUGE = 1e300


def _shown(x):
    try:
        return np.asarray(x).tolist()
    except Exception:  # pragma: no cover - an object numpy cannot even wrap
        return repr(x)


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
    check_inputs : bool
        ``True`` (default): every public function refuses a non-finite input (NaN, inf) with a
        :class:`~adrcarm.errors.ConfigError`, at the cost of one sum per argument (~0.2-0.4 us,
        measured in tests/robot/test_input_checks.py and benchmarks/bench_input_checks.py). ``False`` skips that test
        alone (a caller that has already checked its arrays); the shape, type and frame checks,
        which keep Pinocchio from reading past an array, always run.
    """

    check_inputs: bool = True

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
        self._shape = (self.n,)
        self._nframes = len(self.model.frames)
        self._ik_solver = None
        self._fk_chain = self._fk_work = None     # compiled FK (frame_positions), made on first use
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
        """Pinocchio frame id of ``frame`` (None: the tool; a name; or an id ``0 <= id < nframes``).

        Raises
        ------
        ConfigError
            An unknown name, an id out of range (Pinocchio does not check ids: an id past the
            end would read outside its frame table), or another type.
        """
        if frame is None:
            return self.tool_frame_id
        if isinstance(frame, (int, np.integer)) and not isinstance(frame, (bool, np.bool_)):
            fid = int(frame)
            if not 0 <= fid < self._nframes:
                raise ConfigError(f"{self.name}", "frame", fid,
                                  f"a frame id 0..{self._nframes - 1} or a frame name "
                                  f"({', '.join(f.name for f in self.model.frames)})")
            return fid
        if isinstance(frame, str):
            if not self.model.existFrame(frame):
                from .._infra.schema import did_you_mean

                names = [f.name for f in self.model.frames]
                hint = did_you_mean(frame, names)
                raise ConfigError(f"{self.name}", "frame", frame,
                                  f"a frame of the model; {hint}frames: {', '.join(names)}")
            return int(self.model.getFrameId(frame))
        raise ConfigError(f"{self.name}", "frame", _shown(frame),
                          "None (the tool), a frame name or an integer frame id")

    # ------------------------------------------------------------------ input checks
    def _vec(self, x, fn: str, name: str, what: str) -> np.ndarray:
        """``x`` as a float ``(n,)`` array, or a ConfigError naming the function and argument.

        The common case (a float64 ``(n,)`` ndarray) costs three attribute tests and one sum;
        everything else takes :meth:`_vec_slow`.
        """
        if x.__class__ is _ndarray and x.dtype.char == "d" and x.shape == self._shape:
            if not self.check_inputs or _isfinite(sum(x.tolist())):
                return x
        return self._vec_slow(x, fn, name, what)

    def _vec_slow(self, x, fn, name, what):
        n = self.n
        expected = f"{n} real, finite {what} (an array of shape ({n},))"
        where = f"{self.name}.{fn}()"
        if isinstance(x, (str, bytes)) or x is None:
            raise ConfigError(where, name, x, expected)
        try:
            a = np.asarray(x)
        except Exception:
            raise ConfigError(where, name, repr(x), expected) from None
        if a.dtype.kind not in "iuf":  # complex, bool, object, strings
            kind = {"c": "complex", "b": "boolean", "O": "object", "U": "text",
                    "S": "bytes"}.get(a.dtype.kind, str(a.dtype))
            raise ConfigError(where, name, _shown(a) if a.size <= 12 else f"{kind} array",
                              f"{expected}; got a {kind} array")
        if a.shape != self._shape:
            raise ConfigError(where, name, f"array of shape {a.shape}",
                              f"{expected}; reshape it (e.g. np.ravel) if it holds one vector")
        a = np.ascontiguousarray(a, dtype=float)
        if self.check_inputs and not _isfinite(sum(a.tolist())):
            bad = ~np.isfinite(a)
            if bad.any():
                j = int(np.argmax(bad))
                raise ConfigError(where, name, a.tolist(),
                                  f"{expected}; entry {j + 1} is {a[j]} (set robot.check_inputs "
                                  "= False only if non-finite values are meant)")
            j = int(np.argmax(np.abs(a)))
            raise ConfigError(where, name, a.tolist(),
                              f"{expected} of a plausible size; entry {j + 1} is {a[j]:g} "
                              f"(entries whose sum overflows are never a joint quantity)")
        return a

    def _pose(self, T, fn: str) -> np.ndarray:
        """``T`` as a homogeneous transform, or a KinematicsError saying what is wrong."""
        where = f"{self.name}.{fn}()"
        try:
            A = np.asarray(T)
        except Exception:
            raise KinematicsError(f"{where}: T = {T!r}: a (4, 4) homogeneous transform") from None
        if A.dtype.kind not in "iuf" or A.shape != (4, 4):
            raise KinematicsError(f"{where}: T (shape {A.shape}, dtype {A.dtype}): a real (4, 4) "
                                  "homogeneous transform [R p; 0 0 0 1]")
        A = np.asarray(A, dtype=float)
        if not np.all(np.isfinite(A)):
            raise KinematicsError(f"{where}: T = {A.tolist()}: a finite transform (it holds NaN "
                                  "or inf)")
        if np.abs(A[3] - (0.0, 0.0, 0.0, 1.0)).max() > 1e-9:
            raise KinematicsError(f"{where}: T bottom row = {A[3].tolist()}: [0, 0, 0, 1] (a "
                                  "homogeneous transform; a projective matrix is not a pose)")
        R = A[:3, :3]
        err = float(np.abs(R.T @ R - np.eye(3)).max())
        if err > 1e-6 or np.linalg.det(R) <= 0:
            raise KinematicsError(f"{where}: T rotation part = {np.round(R, 6).tolist()}: an "
                                  f"orthonormal rotation with det +1 (|R^T R - I| = {err:.2g}, "
                                  f"det = {np.linalg.det(R):.6g}); re-orthonormalise it")
        return A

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
        fid = self.tool_frame_id if frame is None else self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, self._vec(q, "fk", "q", "joint angles [rad]"))
        return pin.updateFramePlacement(self.model, self.data, fid).homogeneous

    def frame_positions(self, q, frame=None) -> np.ndarray:
        """Origins of a frame (default: the tool point) over many configurations ``q`` ``(N, n)``:
        ``(N, 3)`` [m], the translation of :meth:`fk` row by row, in one compiled pass
        (:func:`adrcarm.robot.rbd.frame_positions`, checked against Pinocchio's FK)."""
        from . import rbd

        fid = self.tool_frame_id if frame is None else self.frame_id(frame)
        q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
        if q.ndim != 2 or q.shape[1] != self.n:
            raise ConfigError(f"{self.name}.frame_positions()", "q", f"shape {q.shape}",
                              f"joint angles of shape (N, {self.n}) [rad]")
        if self._fk_chain is None:
            self._fk_chain = rbd.chain_from_model(self.model)
            self._fk_work = rbd.make_work(self._fk_chain)
        f = self.model.frames[fid]
        out = np.empty((q.shape[0], 3))
        if f.parentJoint == 0:      # a frame on the universe
            out[:] = f.placement.translation
            return out
        rbd.frame_positions(self._fk_chain, self._fk_work, q, int(f.parentJoint) - 1,
                            np.array(f.placement.translation, dtype=float), out)
        return out

    def jacobian(self, q, frame=None) -> np.ndarray:
        """Geometric Jacobian ``(6, n)``, rows ``[v; w]`` of the frame origin, base axes.

        ``v`` [m/s per rad/s], ``w`` [rad/s per rad/s].
        """
        fid = self.tool_frame_id if frame is None else self.frame_id(frame)
        return pin.computeFrameJacobian(self.model, self.data,
                                        self._vec(q, "jacobian", "q", "joint angles [rad]"), fid,
                                        _LWA)

    def jacobian_dot_qd(self, q, qd, frame=None) -> np.ndarray:
        """Classical acceleration bias ``Jdot(q, qd) qd`` ``(6,)`` of the frame origin, base axes.

        So that ``[a; alpha] = J qdd + jacobian_dot_qd(q, qd)`` [m/s^2; rad/s^2].
        """
        fid = self.tool_frame_id if frame is None else self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data,
                              self._vec(q, "jacobian_dot_qd", "q", "joint angles [rad]"),
                              self._vec(qd, "jacobian_dot_qd", "qd", "joint speeds [rad/s]"),
                              self._zero)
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
        T = self._pose(T, "ik")
        seed = self.q_home if seed is None else self._vec(seed, "ik", "seed", "joint angles [rad]")
        return self._solver().ik(T, seed)

    def ik_all(self, T) -> list:
        """All valid inverse-kinematics solutions of the tool pose ``T`` (up to 8 for PUMA-type)."""
        return self._solver().ik_all(self._pose(T, "ik_all"))

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia ``M(q) + diag(eta^2 J_m)`` [kg m^2], ``(n, n)``."""
        M = pin.crba(self.model, self.data, self._vec(q, "mass_matrix", "q", "joint angles [rad]"))
        M = np.triu(M) + np.triu(M, 1).T
        M[np.diag_indices(self.n)] += self._armature
        return M

    def gravity(self, q) -> np.ndarray:
        """Gravity torque ``g(q)`` [N m], ``(n,)`` (the torque that holds the arm still)."""
        return pin.computeGeneralizedGravity(
            self.model, self.data, self._vec(q, "gravity", "q", "joint angles [rad]")).copy()

    def coriolis(self, q, qd) -> np.ndarray:
        """Coriolis and centrifugal torque ``C(q, qd) qd`` [N m], ``(n,)``."""
        q = self._vec(q, "coriolis", "q", "joint angles [rad]")
        qd = self._vec(qd, "coriolis", "qd", "joint speeds [rad/s]")
        return pin.rnea(self.model, self.data, q, qd, self._zero) - \
            pin.computeGeneralizedGravity(self.model, self.data, q)

    def _friction_pair(self, qd):
        n, v = self.n, self._fr_v
        v[:n] = qd
        v[n:] = qd
        friction_pair(v, self._fr_table, self._fr_F, self._fr_D)
        return self._fr_F, self._fr_D

    def friction(self, qd) -> np.ndarray:
        """Total friction at the joint ``F_joint(qd) + eta F_motor(eta qd)`` [N m], ``(n,)``."""
        F, _ = self._friction_pair(self._vec(qd, "friction", "qd", "joint speeds [rad/s]"))
        return F[: self.n] + F[self.n:]

    def friction_derivative(self, qd) -> np.ndarray:
        """``d friction / d qd`` [N m s/rad], ``(n,)``."""
        _, D = self._friction_pair(self._vec(qd, "friction_derivative", "qd",
                                             "joint speeds [rad/s]"))
        return D[: self.n] + D[self.n:]

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """Joint torque [N m] for ``(q, qd, qdd)``.

        ``tau = (M + armature) qdd + C qd + g + F_joint(qd) + eta F_motor(eta qd)``
        (:meth:`inverse_dynamics_rows` of one row).
        """
        q = self._vec(q, "inverse_dynamics", "q", "joint angles [rad]")
        qd = self._vec(qd, "inverse_dynamics", "qd", "joint speeds [rad/s]")
        qdd = self._vec(qdd, "inverse_dynamics", "qdd", "joint accelerations [rad/s^2]")
        return self.inverse_dynamics_rows(q[None], qd[None], qdd[None])[0]

    def inverse_dynamics_rows(self, q, qd, qdd) -> np.ndarray:
        """:meth:`inverse_dynamics` of every row of ``(N, n)`` arrays, ``(N, n)`` [N m]: one
        ``pin.rnea`` per row, the armature and friction terms on the whole arrays (the same
        operations in the same order, so each row equals a single call to the last bit)."""
        where = f"{self.name}.inverse_dynamics_rows()"
        arrs = []
        for name, x in (("q", q), ("qd", qd), ("qdd", qdd)):
            a = np.ascontiguousarray(np.asarray(x, dtype=float))
            if a.ndim != 2 or a.shape[1] != self.n or (arrs and a.shape != arrs[0].shape):
                raise ConfigError(where, name, f"shape {a.shape}", f"an (N, {self.n}) array, the "
                                  "shape of q")
            if self.check_inputs and not np.all(np.isfinite(a)):
                raise ConfigError(where, name, "non-finite values", "finite values")
            arrs.append(a)
        q, qd, qdd = arrs
        n = self.n
        rnea = np.empty_like(q)
        for k in range(len(q)):
            rnea[k] = pin.rnea(self.model, self.data, q[k], qd[k], qdd[k])
        F, D = np.empty((len(q), 2 * n)), np.empty((len(q), 2 * n))
        t = self._fr_table
        stribeck_columns(np.hstack([qd, qd]), t[0], t[1], t[2], t[3], t[4], F, D)
        return rnea + self._armature * qdd + (F[:, :n] + F[:, n:])

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """Joint acceleration [rad/s^2], the exact inverse of :meth:`inverse_dynamics`."""
        q = self._vec(q, "forward_dynamics", "q", "joint angles [rad]")
        qd = self._vec(qd, "forward_dynamics", "qd", "joint speeds [rad/s]")
        tau = self._vec(tau, "forward_dynamics", "tau", "joint torques [N m]")
        F, _ = self._friction_pair(qd)
        return pin.aba(self._model_arm, self._data_arm, q, qd,
                       tau - (F[: self.n] + F[self.n:])).copy()

    # ------------------------------------------------------------------ variants
    def _finite_array(self, x, shape, name, expected):
        where = f"{self.name}.with_changes()"
        if isinstance(x, (str, bytes, bool, np.bool_)) or x is None:
            raise ConfigError(where, name, x, expected)
        try:
            a = np.asarray(x)
        except Exception:
            raise ConfigError(where, name, repr(x), expected) from None
        if a.dtype.kind not in "iuf" or a.shape != shape:
            raise ConfigError(where, name, _shown(a) if a.size <= 12 else f"shape {a.shape}",
                              expected)
        a = a.astype(float)
        if not np.all(np.isfinite(a)):
            raise ConfigError(where, name, a.tolist(), expected)
        return a

    def _scale(self, x, name):
        """A scale factor: a number or ``(n,)`` numbers, finite and >= 0, as an ``(n,)`` array."""
        n = self.n
        expected = f"a finite factor >= 0, or {n} of them (one per joint)"
        a = self._finite_array(x, np.shape(x) if np.ndim(x) == 0 else (n,), name, expected) \
            if not isinstance(x, (str, bytes)) else None
        if a is None:
            raise ConfigError(f"{self.name}.with_changes()", name, x, expected)
        if np.any(a < 0):
            raise ConfigError(f"{self.name}.with_changes()", name, a.tolist(), expected)
        return np.broadcast_to(a, (n,))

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
        J_extra=None,
        current_bandwidth_scale=1.0,
        gear_damping_scale=1.0,
        static_friction_ratio=None,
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
        J_extra : float or (n,) array, optional
            New inertia the motors drive besides ``J_m`` [kg m^2, motor side] (default: unchanged).
        current_bandwidth_scale : float or (n,) array
            Factor (> 0) on the current-loop bandwidths.
        gear_damping_scale : float or (n,) array
            Factor on the gear damping.
        static_friction_ratio : float or (n,) array, optional
            Joint static friction ``Fs = ratio Fc`` (>= 1; after ``friction_scale``; default:
            unchanged).

        Returns
        -------
        Robot
            A new robot; ``self`` is not modified.
        """
        n = self.n
        ms = self._scale(mass_scale, "mass_scale")
        isc = self._scale(inertia_scale, "inertia_scale")
        fs = self._scale(friction_scale, "friction_scale")
        js = self._scale(J_m_scale, "J_m_scale")
        ks = self._scale(gear_stiffness_scale, "gear_stiffness_scale")
        if np.any(ks <= 0):
            raise ConfigError(f"{self.name}.with_changes()", "gear_stiffness_scale", ks.tolist(),
                              "a finite factor > 0 (a gear without stiffness transmits nothing)")
        where = f"{self.name}.with_changes()"
        pl = Plausibility(where)
        for k in range(n):
            I = self._link_model.inertias[k + 1]
            m = float(I.mass * ms[k])
            hi = BOUNDS["link_mass"].hard_hi
            if m > hi:
                raise ConfigError(where, f"mass_scale[{k}]", float(ms[k]),
                                  f"a factor that keeps link {k + 1}'s mass ({I.mass:g} kg x "
                                  f"{ms[k]:g} = {m:g} kg) at most {hi:g} kg "
                                  f"({BOUNDS['link_mass'].reason})")
            pl.check(f"link {k + 1} mass (mass_scale[{k}] = {ms[k]:g})", m, "link_mass")
            big = float(np.max(np.abs(I.inertia))) * isc[k]
            if not big < 1e6:
                raise ConfigError(where, f"inertia_scale[{k}]", float(isc[k]),
                                  f"a factor that keeps link {k + 1}'s inertia below 1e6 kg m^2 "
                                  f"(it would be {big:g})")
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
            try:
                ok = not isinstance(payload_mass, (bool, np.bool_)) and \
                    isinstance(payload_mass, (int, float, np.integer, np.floating)) and \
                    math.isfinite(float(payload_mass)) and payload_mass >= 0
            except OverflowError:
                ok = False
            if not ok:
                raise ConfigError(where, "payload_mass", _shown(payload_mass),
                                  "a finite mass >= 0 in kg")
            pl.check("payload_mass", float(payload_mass), "payload_mass")
            payload = replace(payload, mass=float(payload_mass))
        if payload_com is not None:
            com = self._finite_array(payload_com, (3,), "payload_com", "3 finite numbers in m "
                                     "(the COM in the flange frame)")
            pl.check("payload_com", com, "length")
            payload = replace(payload, com=frozen_array(com))
        drives = self.drives.replace(J_m=self.drives.J_m * js)
        if np.any(ks != 1.0):
            drives = drives.replace(gear_stiffness=self.drives.gear_stiffness * ks)
        if J_extra is not None:
            drives = drives.replace(J_extra=self._scale(J_extra, "J_extra").copy())
        cs = self._scale(current_bandwidth_scale, "current_bandwidth_scale")
        if np.any(cs <= 0):
            raise ConfigError(where, "current_bandwidth_scale", cs.tolist(),
                              "a finite factor > 0 (a current loop without bandwidth passes no current)")
        if np.any(cs != 1.0):
            drives = drives.replace(current_bandwidth=self.drives.current_bandwidth * cs)
        ds = self._scale(gear_damping_scale, "gear_damping_scale")
        if np.any(ds != 1.0):
            drives = drives.replace(gear_damping=self.drives.gear_damping * ds)
        friction_joint = self.friction_joint.scaled(fs)
        if static_friction_ratio is not None:
            r = self._scale(static_friction_ratio, "static_friction_ratio")
            if np.any(r < 1):
                raise ConfigError(where, "static_friction_ratio", r.tolist(),
                                  "a ratio >= 1 (static friction is at least the Coulomb friction)")
            friction_joint = replace(friction_joint, static=frozen_array(r * friction_joint.coulomb))
        return Robot(
            name=self.name, source=self.source, link_model=link_model, payload=payload,
            flange_joint=self._flange_joint, flange_placement=self._flange_placement,
            tool_frame=self._tool_frame, drives=drives,
            friction_joint=friction_joint,
            friction_motor=self.friction_motor.scaled(fs),
            q_home=self.q_home, q_min=self.q_min, q_max=self.q_max, qd_max=self.qd_max,
            kinematics=self.kinematics, links=links,
        )
