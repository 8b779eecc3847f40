"""The motor-side plant of Eq. 1-7: current loop, gear, rigid or elastic joint, friction, encoder.

The plant is what the controller drives. Its input is the current command ``i_cmd`` [A] of each
drive (the paper's ``u = I_q``, Eq. 9); its output is what a drive sees, the motor encoder angle
``y_motor`` [motor rad], quantised to the encoder resolution, with optional noise and delay. The
controller never sees the true state.

Dynamics, joint side (``q`` link angle, ``theta`` motor angle divided by the gear ratio eta)::

    current loop      i' = omega_c (sat(i_cmd) - i)                  (first order, exact update)
    motor torque      tau_m = eta K_m i                              (Eq. 5, through the gear, Eq. 3)
    rigid joint       (M(q) + eta^2 J_m) q'' + C(q, q') q' + G(q)
                          + F_j(q') + eta F_m(eta q') + tau_load = tau_m        (Eq. 4 and 6)
    elastic joint     eta^2 J_m theta'' = tau_m - tau_s - eta F_m(eta theta') - F_j(theta')
                      M(q) q'' + C(q, q') q' + G(q) + tau_load = tau_s
                      tau_s = K (theta - q) + D (theta' - q')

``M, C, G`` come from Pinocchio (articulated-body algorithm with the implicit terms placed in
``model.armature``), the friction ``F_j`` (joint side, the gear's friction as identified at the
joint; on an elastic joint it acts at the gear, before the compliance -- ``joint_friction_side
= "link"`` moves it past the spring onto the link) and ``F_m`` (motor side) from the robot's
:class:`~adrcarm.robot.Friction` objects, so every function in adrcarm uses the same friction law.

Integration: fixed steps of a linearly implicit (semi-implicit) Euler scheme. Friction and the
gear spring-damper enter implicitly through their derivatives, so Stribeck friction with a narrow
smoothing band and stiff harmonic-drive gears stay stable at any step; positions are
then advanced with the new velocities (symplectic Euler), which keeps the energy of a frictionless,
unforced arm bounded.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import math

import numpy as np
import pinocchio as pin

from ..errors import ConfigError
from ..robot._friction import friction_table
from . import _kernels as _k

LoadFunction = Callable[[float], np.ndarray]

#: automatic substeps keep omega h below this for the stiffest gear mode (docs/plant.md)
OMEGA_H_MAX = 0.5


@dataclass(frozen=True)
class SensorConfig:
    """What the drive measures: the motor encoder.

    Attributes
    ----------
    quantize : round the motor angle to the encoder resolution ``2 pi / encoder_counts``.
    encoder_counts : counts per motor revolution; ``None`` takes the robot's drive data.
    noise_std_motor : standard deviation of white measurement noise [motor rad] (0: none), scalar
        or per joint; added before quantisation.
    delay_ticks : the sample of tick ``k`` is the motor angle of tick ``k - delay_ticks``.
    seed : seed of the noise generator (runs are reproducible).
    """

    quantize: bool = True
    encoder_counts: tuple[float, ...] | None = None
    noise_std_motor: float | tuple[float, ...] = 0.0
    delay_ticks: int = 0
    seed: int = 0


@dataclass(frozen=True)
class PlantConfig:
    """How the plant is built.

    Attributes
    ----------
    elastic : ``True`` elastic joints (needs finite gear stiffness on every joint), ``False`` rigid,
        ``None`` elastic exactly when the robot file gives finite stiffness for every joint.
    current_loop : first-order current loop at the drives' bandwidth; ``False`` makes it ideal
        (the current equals the saturated command at once).
    friction : apply joint and motor friction.
    substeps : integration steps per simulator tick; ``None`` (default) chooses them: 2 for a
        rigid arm (100 us at the 200 us tick), and for an elastic one enough that the stiffest gear
        mode ``omega`` (link against rotor through the spring, at the reset pose) has
        ``omega h <= 0.5`` (5 for the JR605: its joint-6 link mode is at 1.7 kHz). docs/plant.md
        shows the convergence behind the rule.
    sensors : the encoder model.
    joint_friction_side : elastic joints only: ``"gear"`` (default) the joint friction acts on the
        motor/gear side of the compliance, as the gear's own friction does; ``"link"`` on the link
        side (bearing friction). On the link side a light wrist link (joint 6: 2e-5 kg m^2)
        makes Coulomb friction far stiffer than a 40 us step resolves: raise ``substeps``.
    command_delay_ticks : the current command computed at tick ``k`` is applied over
        ``[t_{k+d}, t_{k+d+1}]`` (a drive applies what it computed from the previous sample: d = 1).
        Unlike a sensor delay, the encoder sample of tick ``k`` is still the angle at ``t_k``, so a
        logged sample compares with the reference of the same instant.
    current_noise_std : standard deviation [A] of white noise on the current loop's reference
        (current-sensor noise, torque ripple), drawn once per tick; the 1 kHz loop filters it to
        about 0.75 of this at its output. 0: none.
    start_holding : at reset the drive already holds the arm against gravity (current and gear
        deflection in static equilibrium), as a servo does before a move starts. ``False`` starts
        from zero current.
    """

    elastic: bool | None = None
    current_loop: bool = True
    friction: bool = True
    substeps: int | None = None
    sensors: SensorConfig = field(default_factory=SensorConfig)
    command_delay_ticks: int = 0
    current_noise_std: float = 0.0
    joint_friction_side: str = "gear"
    start_holding: bool = True


def _per_joint(value, n: int, key: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ConfigError("plant", key, value, f"a number or a list of {n} numbers")
    return arr


class Plant:
    """The simulated arm with its drives and encoders (Eq. 1-7); see the module docstring.

    Parameters
    ----------
    robot : the plant's *true* robot (:class:`adrcarm.robot.Robot`).
    config : :class:`PlantConfig`.
    tau_load : optional function of time returning the joint-side load torque ``tau_load`` of
        Eq. 4 [N m], shape ``(n,)``; a positive load needs a positive motor torque to hold.
        It is evaluated once per simulator tick and held over the tick.

    State (public, joint side): ``q, qd`` link; ``theta, thetad`` motor angle / eta (equal to
    ``q, qd`` for a rigid joint); ``i`` actual current [A].
    """

    def __init__(self, robot, config: PlantConfig | None = None, tau_load: LoadFunction | None = None):
        config = config or PlantConfig()
        self.robot = robot
        self.config = config
        self.n = n = robot.n
        self.tau_load_fn = tau_load
        if config.substeps is not None and (int(config.substeps) != config.substeps or config.substeps < 1):
            raise ConfigError("plant", "substeps", config.substeps, "a whole number >= 1, or None (automatic)")
        self.omega_gear_max = 0.0  # the stiffest gear mode [rad/s], set at reset
        self.substeps = config.substeps

        dr = robot.drives
        self.eta = np.asarray(dr.eta, dtype=float)
        self.k_m = np.asarray(dr.k_m, dtype=float)
        self.J_a = np.asarray(dr.armature, dtype=float)  # eta^2 J_m, joint side
        self.i_peak = np.asarray(dr.i_peak, dtype=float)
        self.omega_c = np.asarray(dr.current_bandwidth, dtype=float)
        K = np.asarray(dr.gear_stiffness, dtype=float)
        finite = np.isfinite(K)
        if config.elastic is None:
            self.elastic = bool(finite.all())
        else:
            self.elastic = bool(config.elastic)
            if self.elastic and not finite.all():
                bad = int(np.flatnonzero(~finite)[0])
                raise ConfigError(
                    getattr(robot, "source", robot.name), f"drives.gear_stiffness[{bad}]", K[bad],
                    "a finite stiffness [N m/rad] on every joint for an elastic plant (or elastic = false)")
        self.K = np.where(finite, K, 0.0)
        self.D_g = _per_joint(dr.gear_damping, n, "gear_damping") if self.elastic else np.zeros(n)

        if config.joint_friction_side not in ("gear", "link"):
            raise ConfigError("plant", "joint_friction_side", config.joint_friction_side, '"gear" or "link"')
        self._friction_on_link = config.joint_friction_side == "link"
        self._fr = friction_table(robot.friction_joint, robot.friction_motor, self.eta)
        self._has_friction = bool(config.friction)

        sens = config.sensors
        counts = dr.encoder_counts if sens.encoder_counts is None else sens.encoder_counts
        counts = _per_joint(counts, n, "sensors.encoder_counts")
        if np.any(counts <= 0):
            raise ConfigError("plant", "sensors.encoder_counts", counts.tolist(), "positive counts per revolution")
        self.encoder_resolution = 2.0 * np.pi / counts  # motor rad per count
        self.noise_std = _per_joint(sens.noise_std_motor, n, "sensors.noise_std_motor")
        if np.any(self.noise_std < 0):
            raise ConfigError("plant", "sensors.noise_std_motor", sens.noise_std_motor, "a standard deviation >= 0")
        if int(sens.delay_ticks) != sens.delay_ticks or sens.delay_ticks < 0:
            raise ConfigError("plant", "sensors.delay_ticks", sens.delay_ticks, "a whole number of ticks >= 0")
        self.delay_ticks = int(sens.delay_ticks)
        d = config.command_delay_ticks
        if int(d) != d or d < 0:
            raise ConfigError("plant", "command_delay_ticks", d, "a whole number of ticks >= 0")
        self.command_delay_ticks = int(d)
        self._cmd_buf = np.zeros((self.command_delay_ticks + 1, n))
        self._cmd_pos = 0
        self._rng = np.random.default_rng(sens.seed)
        if not config.current_noise_std >= 0:
            raise ConfigError("plant", "current_noise_std", config.current_noise_std, "a standard deviation >= 0 A")
        self._rng_i = np.random.default_rng(sens.seed + 1)

        # A private copy of the model: its armature carries the implicit terms of each step.
        self.model = pin.Model(robot.model)
        self.data = self.model.createData()
        self._model0 = pin.Model(robot.model)
        self._model0.armature = np.zeros(n)
        self._data0 = self._model0.createData()

        self.q = np.zeros(n)
        self.qd = np.zeros(n)
        self.theta = np.zeros(n)
        self.thetad = np.zeros(n)
        self.i = np.zeros(n)
        self.tau_load = np.zeros(n)
        self._const_dt = None
        self._arm, self._tau, self._r_m, self._P_m = (np.zeros(n) for _ in range(4))
        self._delay_buf = np.zeros((self.delay_ticks + 1, n))
        self._delay_pos = 0

    # ------------------------------------------------------------------ state
    # The compiled kernels update the state in place; assignments are copied into our own
    # contiguous float arrays so that an outside array is never written to.
    def _state(name):
        attr = "_" + name

        def get(self):
            return getattr(self, attr)

        def set(self, value):
            setattr(self, attr, np.array(value, dtype=float).reshape(self.n))

        return property(get, set)

    q = _state("q")
    qd = _state("qd")
    theta = _state("theta")
    thetad = _state("thetad")
    i = _state("i")
    del _state

    # ------------------------------------------------------------------ set-up
    def reset(self, q0, qd0=None) -> None:
        """Put the arm at rest (or at ``qd0``) with its *motors* at ``q0`` (joint side).

        With ``start_holding`` the drive holds the arm as a servo does before a move: the current
        balances gravity and the load, and an elastic gear is wound to its static deflection, so
        the encoders read ``q0`` while the links sag to ``q`` with ``K (q0 - q) = G(q) + tau_load``
        (a semi-closed loop places the motor, not the link).
        """
        n = self.n
        q0 = np.array(q0, dtype=float).reshape(n)
        self.qd = np.zeros(n) if qd0 is None else np.array(qd0, dtype=float).reshape(n)
        self.thetad = self.qd.copy()
        self.tau_load = self._load(0.0)
        self.theta = q0.copy()
        self.q = q0.copy()
        if self.config.start_holding:
            if self.elastic:
                for _ in range(50):  # fixed point: converges since |dG/dq| << K
                    hold = pin.computeGeneralizedGravity(self._model0, self._data0, self.q) + self.tau_load
                    q_new = q0 - hold / self.K
                    done = np.abs(q_new - self.q).max() < 1e-15
                    self.q = q_new
                    if done:
                        break
            hold = pin.computeGeneralizedGravity(self._model0, self._data0, self.q) + self.tau_load
            self.i = np.clip(hold / (self.eta * self.k_m), -self.i_peak, self.i_peak)
        else:
            self.i = np.zeros(n)
        if self.elastic:
            M = pin.crba(self._model0, self._data0, self.q)
            m_link = np.diag(M)  # the link inertia each spring sees (no armature in _model0)
            self.omega_gear_max = float(np.max(np.sqrt(self.K * (1.0 / m_link + 1.0 / self.J_a))))
        self._const_dt = None  # recompute the step constants (and automatic substeps)
        self._cmd_buf[:] = self.i  # the drive was holding: its past commands were the holding current
        self._cmd_pos = 0
        y = self.eta * self.theta
        self._delay_buf[:] = y
        self._delay_pos = 0

    def _load(self, t: float) -> np.ndarray:
        if self.tau_load_fn is None:
            return np.zeros(self.n)
        tau = np.asarray(self.tau_load_fn(t), dtype=float)
        if tau.shape != (self.n,):
            tau = np.broadcast_to(tau, (self.n,)).astype(float)
        return tau

    # ------------------------------------------------------------------ sensing
    @property
    def q_motor(self) -> np.ndarray:
        """True motor angle [motor rad]."""
        return self.eta * self.theta

    def measure(self) -> np.ndarray:
        """The encoder sample of this instant (noise, quantisation, delay) [motor rad].

        Call once per simulator tick: each call pushes the true angle into the delay line.
        """
        y = self.eta * self.theta
        if self.delay_ticks:
            buf = self._delay_buf
            self._delay_pos = (self._delay_pos + 1) % buf.shape[0]
            buf[self._delay_pos] = y
            y = buf[(self._delay_pos + 1) % buf.shape[0]]  # the oldest: d ticks ago
        if self.noise_std.any():
            y = y + self.noise_std * self._rng.standard_normal(self.n)
        if self.config.sensors.quantize:
            res = self.encoder_resolution
            y = np.round(y / res) * res
        return y

    # ------------------------------------------------------------------ dynamics
    def _constants(self, dt: float):
        """Step constants, computed once per tick length (they depend on h only)."""
        if self._const_dt != dt:
            if self.config.substeps is None:
                self.substeps = max(2, math.ceil(dt * self.omega_gear_max / OMEGA_H_MAX)) if self.elastic else 2
            h = dt / self.substeps
            C = h * self.K + self.D_g
            self._const = {
                "h": h,
                "decay": np.exp(-self.omega_c * h) if self.config.current_loop else np.zeros(self.n),
                "C": C, "hC": h * C, "Pm0": self.J_a + h * C, "torque_per_amp": self.eta * self.k_m,
            }
            self._const_dt = dt
        return self._const

    def step(self, i_cmd: np.ndarray, t: float, dt: float) -> None:
        """Advance from ``t`` to ``t + dt`` with the current command ``i_cmd`` [A] held."""
        c = self._constants(dt)
        if self.tau_load_fn is not None:
            self.tau_load = self._load(t)
        if self.command_delay_ticks:
            buf = self._cmd_buf
            self._cmd_pos = (self._cmd_pos + 1) % buf.shape[0]
            buf[self._cmd_pos] = i_cmd
            i_cmd = buf[(self._cmd_pos + 1) % buf.shape[0]]  # computed d ticks ago
        if self.config.current_noise_std:
            i_cmd = i_cmd + self.config.current_noise_std * self._rng_i.standard_normal(self.n)
        i_c = np.clip(i_cmd, -self.i_peak, self.i_peak)
        if not self.elastic and self._theta is not self._q:  # a rigid joint: theta is q
            self._theta, self._thetad = self._q, self._qd
        h, decay, kt = c["h"], c["decay"], c["torque_per_amp"]
        arm, tau, tl = self._arm, self._tau, np.ascontiguousarray(self.tau_load, dtype=float)
        model, data, fr, hf = self.model, self.data, self._fr, self._has_friction
        if self.elastic:
            C, hC, Pm0, r_m, P_m = c["C"], c["hC"], c["Pm0"], self._r_m, self._P_m
            for _ in range(self.substeps):
                _k.elastic_pre(self._i, kt, self._q, self._qd, self._theta, self._thetad, self.K, C, hC, Pm0, h,
                               fr, hf, self._friction_on_link, tl, arm, tau, r_m, P_m)
                model.armature = arm
                a = pin.aba(model, data, self._q, self._qd, tau)
                _k.elastic_post(a, h, hC, r_m, P_m, self._q, self._qd, self._theta, self._thetad, self._i, i_c,
                                decay)
        else:
            for _ in range(self.substeps):
                _k.rigid_pre(self._i, kt, self._qd, self.J_a, h, fr, hf, tl, arm, tau)
                model.armature = arm
                a = pin.aba(model, data, self._q, self._qd, tau)
                _k.rigid_post(a, h, self._q, self._qd, self._i, i_c, decay)

    # ------------------------------------------------------------------ checks
    def energy(self) -> float:
        """Kinetic + potential + spring energy [J] (for conservation tests)."""
        m, d = self._model0, self._data0
        ek = pin.computeKineticEnergy(m, d, self.q, self.qd)
        ep = pin.computePotentialEnergy(m, d, self.q)
        if self.elastic:
            ek += 0.5 * float(self.J_a @ self.thetad**2)
            ep += 0.5 * float(self.K @ (self.theta - self.q) ** 2)
        else:
            ek += 0.5 * float(self.J_a @ self.qd**2)
        return float(ek + ep)

    def resolved_config(self) -> dict:
        """The plant as built, JSON-able (stored with every result)."""
        return {
            "elastic": self.elastic,
            "current_loop": self.config.current_loop,
            "friction": self.config.friction,
            "substeps": self.substeps,
            "start_holding": self.config.start_holding,
            "current_noise_std": self.config.current_noise_std,
            "joint_friction_side": self.config.joint_friction_side if self.elastic else None,
            "encoder_resolution_motor_rad": self.encoder_resolution.tolist(),
            "noise_std_motor": self.noise_std.tolist(),
            "delay_ticks": self.delay_ticks,
            "command_delay_ticks": self.command_delay_ticks,
            "quantize": self.config.sensors.quantize,
            "gear_stiffness": self.K.tolist() if self.elastic else None,
            "gear_damping": self.D_g.tolist() if self.elastic else None,
            "current_bandwidth": self.omega_c.tolist(),
            "i_peak": self.i_peak.tolist(),
        }

