"""``SlipperyBiped-v0/v1/v2``: AMBER-3M walking on ground of random friction, HZD reference
inside."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import EzPickle

from slippery_biped_env.control import (
    DEFAULT_PD_GAINS,
    REFERENCE_CONTROLLERS,
    FrictionEstimator,
    GaitBlend,
    InputOutputLinearizing,
    OutputPD,
)
from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.envs import DEFAULT_CONTROL_PERIOD_S, arguments
from slippery_biped_env.envs.backend import BACKENDS, PhysicsBackend, make_backend
from slippery_biped_env.envs.info import StepInfo
from slippery_biped_env.envs.physics import WalkerPhysics
from slippery_biped_env.envs.rendering import BipedRenderer, require_display
from slippery_biped_env.envs.task import REWARD_KEYS, RewardWeights, SpeedWindow, WalkingTask
from slippery_biped_env.gait import PoincareMap, load_gait
from slippery_biped_env.gait.adaptive import AdaptiveGaits, is_adaptive
from slippery_biped_env.gait.poincare import NoConsistentStart, ReturnMapFailed
from slippery_biped_env.hybrid import FrictionField, PassiveController
from slippery_biped_env.hybrid.controller import Controller
from slippery_biped_env.hybrid.sampling import SampleClock
from slippery_biped_env.hybrid.validation import all_finite
from slippery_biped_env.metrics import mcot_plus

__all__ = ["FRICTION_DISTRIBUTIONS", "INFO_KEYS", "SlipperyBipedEnv"]

#: How a ``friction`` range is drawn per episode.
FRICTION_DISTRIBUTIONS = ("uniform", "log-uniform")

#: The info keys every reset and step returns (the ``reward_*`` terms come on top).
INFO_KEYS = (
    "x_position",
    "x_velocity",
    "domain",
    "stance_leg",
    "mu",
    "events",
    "contact_force",
    "contact_forces",
    "foot_modes",
    "torque",
    "reference_torque",
    "motor_work",
    "positive_work",
    "friction_work",
    "impact_loss",
    "energy",
    "slip_distance",
    "steps_walked",
    "mcot_plus",
    "termination_reason",
)
_ANGLE, _RATE, _SPEED = (-np.pi, np.pi), (-50.0, 50.0), (-10.0, 10.0)
#: Bounds of the observation (see the table in the class docstring); values are clipped to them.
_OBSERVATION_BOUNDS = np.array(
    [
        *[(0.0, 2.0), *[_ANGLE] * 5, _SPEED, _SPEED, *[_RATE] * 5, (-2.0, 3.0), (-1.0, 1.0)],
        (0.0, arguments.MAX_FRICTION),  # mu (observe_friction)
        (0.0, arguments.MAX_FRICTION),  # its estimate (observe_friction_estimate)
    ]
)


class SlipperyBipedEnv(gym.Env, EzPickle):
    r"""
    ## Description
    AMBER-3M, the planar five-link point-foot biped of Ma, Or and Ames, "Dynamic Walking on
    Slippery Surfaces", walking on ground whose Coulomb friction coefficient is drawn anew every
    episode (dry to lubricated), optionally with patches of other friction. The physics is the
    exact stick/slip hybrid simulator (:mod:`slippery_biped_env.hybrid`): the stance foot sticks or
    slides according to the friction cone, impacts are sticking or slipping, every event is located
    in time and reported. Inside the simulator an HZD reference controller tracks a gait from the
    shipped library (PD on the virtual constraints by default, as on the robot), so with a zero
    action in the default ``"residual"`` mode the env *is* the reference controller; the agent adds
    torque on top of it. In ``"torque"`` mode the agent commands the motors alone.

    ## Action Space
    ``Box(-1, 1, (4,), float32)``, in stance order (the legs swap roles at every step):

    | Num | Action | Min | Max | Unit |
    |-----|--------|-----|-----|------|
    | 0 | stance knee | -1 | 1 | ``residual_scale`` N m (residual) or 40 N m (torque) |
    | 1 | stance hip | -1 | 1 | as above |
    | 2 | swing hip | -1 | 1 | as above |
    | 3 | swing knee | -1 | 1 | as above |

    Residual mode applies ``u = u_ref(x) + residual_scale * a``, torque mode ``u = 40 a``; either
    way torques saturate at +-40 N m. The action is held for ``control_period`` seconds. With
    ``reference_rate`` (v2's default) the reference controller is a sampled-data controller, as
    on the robot: at every sample it computes ``u_ref`` from the state and the stance foot's
    contact mode at that instant, and each motor holds ``u_ref + residual_scale * a`` until the
    next sample (the action is held per motor: a touchdown that relabels the legs inside a sample
    does not move it to another motor). Samples are taken every ``1 / reference_rate`` s from the
    start of each control period and at every walking touchdown (impact), from the post-impact
    state. With ``reference_rate=None`` (v0, v1) the reference acts in continuous time inside
    the integration and the action is held in stance order. Actions outside [-1, 1] are clipped.

    ## Observation Space
    ``Box(low, high, (15,), float64)``, one more with ``observe_friction`` and one more with
    ``observe_friction_estimate``; stance order, no absolute x; values are clipped to the bounds:

    | Num | Observation | Min | Max | Unit |
    |-----|-------------|-----|-----|------|
    | 0 | hip height | 0 | 2 | m |
    | 1 | torso pitch (positive leans forward) | -pi | pi | rad |
    | 2-5 | stance knee, stance hip, swing hip, swing knee angles | -pi | pi | rad |
    | 6-7 | hip horizontal and vertical velocity | -10 | 10 | m/s |
    | 8 | torso pitch rate | -50 | 50 | rad/s |
    | 9-12 | joint angular velocities (same order) | -50 | 50 | rad/s |
    | 13 | phase variable tau of the gait (0 at touchdown, 1 at the next) | -2 | 3 | 1 |
    | 14 | stance leg: +1 left, -1 right | -1 | 1 | 1 |
    | 15 | friction coefficient mu under the stance foot (``observe_friction``) | 0 | 10 | 1 |
    | 15 or 16 | the robot's own estimate of mu (``observe_friction_estimate``) | 0 | 10 | 1 |

    The estimate (:class:`~slippery_biped_env.control.FrictionEstimator`) is what a robot can
    know: the contact forces inferred from the commanded torques, the measured accelerations and
    the model, read through Coulomb's law (a sliding foot measures mu, a sticking one bounds it
    from below; an impact is read from its velocity jump), from 1.0 (dry ground) until the
    ground says otherwise. ``observe_friction`` is the oracle. It reads the end of each control
    period and, on the hybrid physics with its sampled reference, also the sample (of the 1 kHz
    reference) at which a foot slid fastest in the period, as an estimator running at the
    controller's rate would (``friction_estimate_samples``). On ground of moderate friction
    (mu = 0.2) the only slides are a few milliseconds after a touchdown, and the first often
    begins and ends between two periods' ends: read at the periods' ends alone
    (``friction_estimate_samples=False``, and MuJoCo's soft contact), the estimate can stay at
    1.0 for a step or two after it.

    ## Adaptive reference
    ``gait="adaptive-0.30"`` runs every shipped gait of 0.30 m/s, sticky and slippery, and picks
    one per step (:mod:`slippery_biped_env.gait.adaptive`): of the gaits that walk at the
    friction it believes in under this reference controller (each gait file records where it
    walks, measured over 20 seeds), of those that settle about as near the nominal speed there
    as the nearest (the library index's speeds), the one that needs the least friction. Under PD
    that is the ice gait at every mu where it walks. It decides after the
    control period in which a step began, from the robot's friction estimate (or, with
    ``adaptive_oracle``, the true mu under the new stance foot): an episode starts on the ice
    gait, climbs one walkable mu per step until a foot slides, then follows the estimate, but
    never down while its gait walks there, and only to the nearest gait down when it must
    (:meth:`~slippery_biped_env.gait.adaptive.AdaptiveGaits.select_from`). A switch
    is blended over the rest of its step (:class:`~slippery_biped_env.control.GaitBlend`), so
    the outputs start from where the joints are. ``info["gait"]`` names the gait in use and
    ``info["friction_estimate"]`` the estimate; ``tau`` in the observation is the phase of the
    gait in use.

    ## Rewards
    ``reward = reward_progress + reward_survival + reward_energy + reward_speed_tracking``, per
    control period ``dt``:

    - ``reward_progress = progress_reward_weight * dx / (v dt)``, with ``dx`` the hip's forward
      progress and ``v`` the gait's nominal speed: 1 per period when walking at that speed;
    - ``reward_survival = survival_reward_weight`` while not terminated;
    - ``reward_energy = -energy_cost_weight * W+ / (m g v dt)``, ``W+`` the positive motor work of
      the period: the integrand of MCOT+, the paper's energy measure;
    - ``reward_speed_tracking = speed_tracking_reward_weight * exp(-((v_avg - v) / w)^2)`` while
      not terminated, ``v_avg`` the hip's mean forward speed over the last second (fewer periods
      at the start of an episode) and ``w = speed_tracking_width`` (m/s): it peaks at the nominal
      speed, whereas progress pays more the faster the robot walks. v0 weighs it 0; v1 weighs
      it 1 and progress 0.

    ``info`` holds the four terms, which sum exactly to the reward.

    ## Info
    Every ``reset`` and ``step`` returns these keys (step quantities cover the control period
    just taken; instantaneous ones are at its end; torques in stance order):
    ``x_position`` (hip, m), ``x_velocity`` (hip, m/s), ``domain`` (``"stick"``, ``"slip"``,
    ``"flight"`` or ``"double"``: both feet on the ground), ``stance_leg``, ``mu`` (under the
    stance foot), ``events`` (this period's graph edges with their times), ``contact_force``
    ((lambda_x, lambda_z) at the stance foot, N), ``contact_forces`` (2 x 2: the same for the
    stance foot, then the other foot; zero for a foot off the ground), ``foot_modes`` (per foot,
    stance first: ``"stick"``, ``"slip"`` or ``"flight"`` for a foot off the ground),
    ``torque`` (applied, saturated, N m), ``reference_torque`` (the reference controller alone;
    zeros in torque mode), ``motor_work``, ``positive_work``, ``friction_work``, ``impact_loss``
    (J, this period), ``energy`` (kinetic + potential now, J), ``slip_distance`` (m, this
    episode), ``steps_walked`` (steps as :mod:`slippery_biped_env.hybrid.steps` defines
    them: touchdowns that swap the stance leg, at least 0.1 s apart), ``mcot_plus`` (episode so
    far; NaN until the hip has moved forward), ``termination_reason`` (None or a name below), and
    the ``reward_*`` terms. The state itself is ``env.unwrapped.qpos`` and ``qvel`` (MuJoCo dof
    order), for plots and offline rendering. The info is a plain ``dict`` (a
    :class:`~slippery_biped_env.envs.info.StepInfo`, whose deep copy, which SB3's ``DummyVecEnv``
    takes at every step, is quick).

    ## Starting State
    The gait's state just before a touchdown, its joint angles and velocities perturbed uniformly
    by ``reset_noise_scale`` (rad, rad/s) on the Poincare section, on a random stance leg; the
    impact is then applied under the episode's friction (a sticking impact on dry ground, a
    slipping one on lubricated ground), so every start is consistent with its own mu.
    If no draw of the start noise (20 tries) gives a touchdown consistent with mu, ``reset``
    raises :class:`~slippery_biped_env.gait.poincare.NoConsistentStart` naming the seed and mu.
    ``reset(options={"friction": mu})`` sets this episode's friction instead of drawing it (the
    patches stay): the same episode as ``gym.make(..., friction=mu)`` with the same seed, without
    building another env.

    ## Episode End
    ``terminated`` on a fall (``info["termination_reason"]``: ``hip_too_low`` (below
    ``min_hip_height``, 0.55 m), ``torso_pitch`` (beyond ``max_torso_pitch``, 0.6 rad),
    ``knee_on_ground``, ``torso_on_ground``, ``joint_limit``)
    or a physics fault (one of :data:`slippery_biped_env.hybrid.FAULT_REASONS`: ``painleve``,
    ``zeno``, ``contact_inconsistent``, ``contact_ambiguous``, ``contact_redundant``,
    ``impact_inconsistent``, ``impact_ambiguous``, ``non_finite``, ``step_underflow``,
    ``stalled``, ``substep_budget``, ``liftoff``; flight and double support are simulated, not
    faults). The fault's detail and evidence are ``env.unwrapped._backend.simulator.fault``: a
    ``painleve`` fault carries the Painleve quantities of its configuration (``J_z D^-1 Jt^T``
    and ``mu_P = W_zz / |W_xz|`` per foot, ``det A`` of the two-contact problem), a ``zeno``
    fault its accumulating edge with the event times. ``truncated`` only by
    the time limit of the registration: 3000 steps (30 s at the default 10 ms control period,
    30 or more walking steps).

    A terminated episode is over: until the next ``reset``, ``step`` raises
    ``gymnasium.error.ResetNeeded`` (as it does before the first ``reset``). A hybrid simulation
    that has faulted has no consistent continuation, and a fall is treated alike, so stepping on
    never returns made-up transitions (Gymnasium's MuJoCo envs keep simulating instead). Vector
    envs and stable-baselines3 reset a terminated copy before stepping it again.

    ## Arguments
    ``gym.make("SlipperyBiped-v2", **kwargs)``; ``SlipperyBiped-v1`` differs only in its
    reference controller (continuous), ``SlipperyBiped-v0`` also in its reward defaults (marked
    v0). Each is checked when the env is made; a bad one raises a ``TypeError`` (wrong kind) or
    a ``ValueError`` (out of range) that names it:

    | Argument | Default | Meaning |
    |----------|---------|---------|
    | ``friction`` | ``(0.1, 1.0)`` | mu in (0, 10], or a (low, high) range drawn per episode |
    | ``friction_patches`` | ``None`` | ``(x_start, x_end, mu)`` strips (x in m, first foot at 0;
    mu in (0, 10]), a sequence of triples or an (n, 3) array |
    | ``friction_distribution`` | ``"uniform"`` | how a ``friction`` range is drawn: ``"uniform"``
    in mu, or ``"log-uniform"`` (uniform in log mu: as many episodes in [0.05, 0.1] as in
    [0.5, 1], for training at the low-friction edge) |
    | ``gait`` | ``"slippery-0.30"`` | a shipped gait's name, a gait file's path, or
    ``"adaptive-<speed>"``: the adaptive reference (below) |
    | ``adaptive_oracle`` | ``False`` | the adaptive reference goes by the true mu under the
    stance foot instead of the robot's estimate |
    | ``action_mode`` | ``"residual"`` | ``"residual"`` over the reference, or ``"torque"`` |
    | ``residual_scale`` | ``10.0`` | N m per unit action in residual mode |
    | ``reference_controller`` | ``"pd"`` | ``"pd"`` (the robot's) or ``"io"`` (IO-linearising) |
    | ``pd_gains`` | ``(600.0, 40.0)`` | Kp in [0, 1e6] N m/rad, Kd in [0, 1e4] N m s/rad |
    | ``io_epsilon`` | ``None`` | 1/s, convergence rate of the IO reference; ``None``: the gait's
    own (the one it was optimised with: 20 for every shipped gait) |
    | ``control_period`` | ``0.01`` | s per env step |
    | ``reset_noise_scale`` | ``0.005`` | rad and rad/s of start perturbation |
    | ``min_hip_height`` | ``0.55`` | m: a hip below it is a fall (``hip_too_low``) |
    | ``max_torso_pitch`` | ``0.6`` | rad: a torso pitched beyond it is a fall (``torso_pitch``) |
    | ``observe_friction`` | ``False`` | append mu to the observation |
    | ``observe_friction_estimate`` | ``False`` | append the robot's estimate of mu (also in info) |
    | ``friction_estimate_samples`` | ``None`` | the estimate also reads, in each control period,
    the reference's sample at which a foot slid fastest; ``None``: wherever there are such samples
    (``physics="hybrid"`` with a sampled reference), ``False``: the periods' ends only |
    | ``progress_reward_weight`` | ``0.0`` (v0: ``1.0``) | weight of ``reward_progress`` |
    | ``survival_reward_weight`` | ``1.0`` | weight of ``reward_survival`` |
    | ``energy_cost_weight`` | ``1.0`` | weight of ``reward_energy`` |
    | ``speed_tracking_reward_weight`` | ``1.0`` (v0: ``0.0``) | its ``reward_speed_tracking`` |
    | ``speed_tracking_width`` | ``0.1`` | m/s, width ``w`` of the speed-tracking bell |
    | ``render_mode`` | ``None`` | ``"human"`` or ``"rgb_array"`` (MuJoCo) |
    | ``width``, ``height`` | ``480, 360`` | rendered image size, pixels (rgb_array: at most the
    model's framebuffer, 1280 x 960) |
    | ``physics`` | ``"hybrid"`` | ``"hybrid"`` (exact) or ``"mujoco"`` (soft contact, for
    sim-to-sim; ``impact_loss`` NaN; see :mod:`slippery_biped_env.envs.mujoco_backend`) |
    | ``reference_rate`` | ``1000.0`` (v0, v1: ``None``) | Hz of the sampled reference controller,
    or ``None`` for continuous control; its period must divide ``control_period`` (and be a
    whole number of MuJoCo's 0.5 ms steps with ``physics="mujoco"``) |

    ## Version History
    - v2: the reference controller is sampled at ``reference_rate`` = 1000 Hz and held per motor
      with the action (above), as on hardware, instead of acting in continuous time. With the
      torque held, the contact problem at every instant has a known input, so the closed-loop
      contact faults of the continuous IO law (``contact_inconsistent``) and the relabelling
      chatter of either law (``zeno``) no longer end episodes on slippery ground. The reward,
      observations and everything else are v1's; with ``physics="mujoco"`` the backend's Python
      (contacts, modes, work integrals) runs once per sample interval, at the controller's rate,
      rather than at every 0.5 ms step (see its module docstring). What remains
      (``benchmarks/soak.py``: 2 of 166 random-residual episodes, besides painleve):
      ``painleve`` where the configuration is one (its evidence shows ``J_z D^-1 Jt^T`` or
      ``det A`` <= 0; with both feet sliding apart the two-contact problem is Painleve well
      below the one-foot threshold of mu ~ 0.4), and a rare ``zeno`` of a foot hopping on and
      off the ground under large residual noise.
      The rate was chosen by measurement (``benchmarks/reference_rate.py``): the lowest rate at
      which speed, MCOT+ and slip per step change by less than 2 %, and the lowest walkable grid
      mu not at all, against the next allowed rate at least 4x higher, for sticky-0.30 and
      slippery-0.30 under PD and IO (zero residual; metrics: 3 seeds, 20 s, at mu = 1 and at
      0.15-0.3 where both rates walk; lowest walkable mu: 10 seeds per grid mu, 10 s). Largest
      change of speed, MCOT+ or slip per step over the four gait/controller pairs:

      | rate (Hz) | against | dry ground (mu = 1) | mu = 0.15-0.3 |
      |---|---|---|---|
      | 100 | 400 | 9.1 % (sticky, IO, MCOT+) | 45 % (slippery, PD, slip at 0.2) |
      | 200 | 1000 | 6.0 % (sticky, IO, MCOT+) | 9.2 % (slippery, IO, slip at 0.15) |
      | 400 | 2000 | 3.6 % (sticky, IO, MCOT+) | 7.7 % (slippery, PD, slip at 0.2) |
      | 500 | 2000 | 2.9 % (sticky, IO, MCOT+) | 3.0 % (slippery, IO, slip at 0.15) |
      | **1000** | 4000 | **1.3 %** (sticky, IO, MCOT+) | 2.5 % (slippery, IO, slip at 0.15) |
      | 2000 | continuous | 0.6 % | 7.6 % (sticky, IO, speed at 0.3) |

      1000 Hz is the lowest rate within 2 % on dry ground and for every PD cell, and for speed
      and MCOT+ everywhere. Two cells miss at every rate MuJoCo allows (its 0.5 ms step caps
      the rate at 2000 Hz): slip per step of the slippery gait under IO at mu = 0.15 (2.5 %
      against 4 kHz; 2000 Hz is still 2.3 % from the continuous law), and the sticky gait under
      IO at mu = 0.3, which slips at the edge of walking, at about half its nominal speed, so
      that its speed and its walking verdict move with any change (2000 Hz: 7.6 % from the
      continuous law). A faster default would cost its rate without meeting either. The lowest
      walkable grid mu is the same at 1000 and 4000 Hz for all four pairs: 0.3 for sticky-0.30
      under PD and IO, 0.12 for slippery-0.30 under PD and IO (IO walks 9 of 10 at 0.1 at both
      rates), with no fault in the 400 episodes of the 1000 Hz grid. The
      sampled law converges to the continuous one at first order in the period (half the error
      per doubling): on dry ground 1000 Hz is within 0.3-1.3 % of the continuous law's speed.
      Since 0.4, in every version (simulator corrections): a ``painleve`` fault carries its
      Painleve quantities and a ``zeno`` fault its event times as evidence; a slide that starts
      from rest with zero acceleration is settled (the Filippov limit) where it used to end in
      ``zeno``; a foot known to rise from the ground that goes down after all is a touchdown
      (it could pass through the ground unseen: a v0/v1 result changes where that happened),
      and both feet may be rising at once (it was a ``substep_budget`` fault); a foot that slides
      onto a patch boundary counts as past it when the contact modes are decided again (the
      crossing repeated at one instant, a ``zeno`` of ``patch`` events); a resting foot exactly
      on the cone boundary with zero slip acceleration, where neither mode holds strictly, takes
      the one that stays consistent (it was ``contact_inconsistent``).
    - v1: the reward tracks the gait's nominal speed (``reward_speed_tracking``, weight 1)
      instead of paying for progress (weight 0), so walking faster than the gait no longer pays;
      the dynamics, observations and the other terms are those of v0.
      Since 0.3, in both versions: ``friction_distribution`` (default ``"uniform"``, as before).
    - v0: first version (``reward_speed_tracking`` is reported, weighted 0). Since 0.2, in both
      versions: double support is simulated (both feet on the ground, each sticking, slipping or
      leaving; two-contact impacts; grazing touchdowns are no impacts), so ``info["domain"]``
      may be ``"double"``, ``info`` gains ``contact_forces`` and ``foot_modes``, and the
      ``double_support`` fault is gone; faults that are not Painleve's have names of their own.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 100}  # noqa: RUF012

    def __init__(
        self,
        friction: float | tuple[float, float] = (0.1, 1.0),
        friction_patches: Sequence[tuple[float, float, float]] | None = None,
        friction_distribution: str = "uniform",
        gait: str = "slippery-0.30",
        adaptive_oracle: bool = False,
        action_mode: str = "residual",
        residual_scale: float = 10.0,
        reference_controller: str = "pd",
        pd_gains: tuple[float, float] = DEFAULT_PD_GAINS,
        io_epsilon: float | None = None,
        control_period: float = DEFAULT_CONTROL_PERIOD_S,
        reset_noise_scale: float = 0.005,
        min_hip_height: float = WalkingTask.min_hip_height_m,
        max_torso_pitch: float = WalkingTask.max_pitch_rad,
        observe_friction: bool = False,
        observe_friction_estimate: bool = False,
        friction_estimate_samples: bool | None = None,
        progress_reward_weight: float = 1.0,
        survival_reward_weight: float = 1.0,
        energy_cost_weight: float = 1.0,
        speed_tracking_reward_weight: float = 0.0,
        speed_tracking_width: float = 0.1,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        physics: str = "hybrid",
        reference_rate: float | None = None,
    ):
        EzPickle.__init__(self, **_local_arguments(locals()))
        self._friction_range = arguments.friction_range(friction)
        self._patches = arguments.friction_patches(friction_patches)
        FrictionField.of(self._friction_range[0], self._patches)  # where the strips lie
        self.friction_distribution = arguments.choice(
            "friction_distribution", friction_distribution, FRICTION_DISTRIBUTIONS
        )
        arguments.choice("action_mode", action_mode, ("residual", "torque"))
        arguments.choice("reference_controller", reference_controller, REFERENCE_CONTROLLERS)
        arguments.choice("physics", physics, tuple(BACKENDS))
        residual_scale = arguments.positive_number("residual_scale", residual_scale)
        control_period = arguments.positive_number("control_period", control_period)
        if io_epsilon is not None:
            io_epsilon = arguments.positive_number("io_epsilon", io_epsilon)
        pd_gains = arguments.pd_gains(pd_gains)
        reset_noise_scale = arguments.finite_number("reset_noise_scale", reset_noise_scale)
        min_hip_height = arguments.positive_number("min_hip_height", min_hip_height)
        max_torso_pitch = arguments.positive_number("max_torso_pitch", max_torso_pitch)
        if not reset_noise_scale >= 0:
            raise ValueError(f"reset_noise_scale must be >= 0, not {reset_noise_scale!r}")
        observe_friction = arguments.flag("observe_friction", observe_friction)
        observe_friction_estimate = arguments.flag(
            "observe_friction_estimate", observe_friction_estimate
        )
        if friction_estimate_samples is not None:
            friction_estimate_samples = arguments.flag(
                "friction_estimate_samples", friction_estimate_samples
            )
        weights = RewardWeights(
            arguments.finite_number("progress_reward_weight", progress_reward_weight),
            arguments.finite_number("survival_reward_weight", survival_reward_weight),
            arguments.finite_number("energy_cost_weight", energy_cost_weight),
            arguments.finite_number("speed_tracking_reward_weight", speed_tracking_reward_weight),
            speed_tracking_width_mps=arguments.positive_number(
                "speed_tracking_width", speed_tracking_width
            ),
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None")
        if render_mode == "human":
            require_display()  # before any work: without a display the viewer aborts Python
        self._render_size = arguments.image_size(width, height)
        arguments.gait(gait)
        adaptive_oracle = arguments.flag("adaptive_oracle", adaptive_oracle)
        timestep = _fixed_timestep(physics)
        reference_rate = arguments.reference_rate(reference_rate, control_period, timestep)

        #: The gaits of an adaptive reference (``gait="adaptive-<speed>"``), else None.
        self.adaptive: AdaptiveGaits | None = None
        if is_adaptive(gait):
            if action_mode == "torque":
                raise ValueError(
                    f"gait {gait!r} adapts the reference controller's gait, and "
                    "action_mode='torque' has no reference controller: use a gait's name"
                )
            self.adaptive = AdaptiveGaits.named(str(gait), reference_controller)
        elif adaptive_oracle:
            raise ValueError("adaptive_oracle=True needs an adaptive gait ('adaptive-<speed>')")
        self.adaptive_oracle = adaptive_oracle
        #: The gait the reference tracks now (an adaptive reference switches it at touchdowns).
        self.gait = self.adaptive.gaits[0] if self.adaptive is not None else load_gait(gait)
        self.action_mode = action_mode
        self.residual_scale = float(residual_scale)
        self.control_period = float(control_period)
        self.reset_noise_scale = float(reset_noise_scale)
        self.observe_friction = observe_friction
        self.observe_friction_estimate = observe_friction_estimate
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.control_period)}

        biped = BipedDynamics.from_robot(self.gait.robot)
        if render_mode == "rgb_array":
            arguments.fits_framebuffer(self._render_size, biped.mjmodel)
        _, p0, p1 = self.gait.controller_gait()
        phase = self.gait.phase_variable
        controller: Controller
        if action_mode == "torque":
            controller = PassiveController()
        else:
            controller = self.gait.reference_controller(
                reference_controller, pd_gains=pd_gains, io_epsilon=io_epsilon
            )
        #: The reference controller's name ("pd" or "io"), and its gains, as made.
        self.reference_controller = reference_controller
        self.pd_gains = pd_gains
        self.io_epsilon = self.gait.epsilon if io_epsilon is None else io_epsilon
        self.physics = physics
        #: Hz, the sampled reference controller's rate; None: continuous control.
        self.reference_rate = reference_rate
        clock = None if reference_rate is None else SampleClock.from_rate(reference_rate)
        estimates = observe_friction_estimate or (self.adaptive is not None and not adaptive_oracle)
        if friction_estimate_samples is None:  # (wherever the samples exist)
            friction_estimate_samples = (
                estimates and physics == "hybrid" and reference_rate is not None
            )
        elif friction_estimate_samples:
            _check_sample_reading(estimates, physics, reference_rate)
        #: Whether the friction estimate also reads each period's fastest-sliding sample.
        self.friction_estimate_samples = friction_estimate_samples
        options: dict[str, Any] = {"sample_clock": clock}
        if friction_estimate_samples:
            options["track_slides"] = True
        backend: PhysicsBackend = make_backend(physics, biped, controller, **options)
        backend.set_ground(FrictionField.of(self._friction_range[0], self._patches))
        self._backend = backend
        self._task = WalkingTask(
            nominal_speed_mps=self.gait.speed_mps,
            weights=weights,
            min_hip_height_m=min_hip_height,
            max_pitch_rad=max_torso_pitch,
        )
        # The task's observation and fall tests are compiled with the features (one call).
        self._physics = WalkerPhysics(backend, (p0, p1), phase, task_outputs=self._task.outputs)
        self._observed_size = self._task.observation_size(self._physics)
        # Only the chart of the Poincare section is used (start states), which needs the biped
        # alone: the map itself, which steps a hybrid simulator, is never called here.
        self._chart = PoincareMap(cast(Any, backend))
        self._speed_window = SpeedWindow(self.control_period)
        self._torque_limit = float(np.max(np.abs(biped.torque_limits)))
        self._mass_kg, self._gravity = biped.tree.total_mass, -biped.tree.gravity[1]
        self._weight_n = self._mass_kg * self._gravity
        self._renderer: BipedRenderer | None = None

        base = _OBSERVATION_BOUNDS.shape[0] - 2  # the rows every observation has
        rows = (
            list(range(base)) + [base] * observe_friction + [base + 1] * observe_friction_estimate
        )
        low, high = _OBSERVATION_BOUNDS[rows, 0], _OBSERVATION_BOUNDS[rows, 1]
        #: The robot's own estimate of mu: observed (``observe_friction_estimate``), or what an
        #: adaptive reference that is no oracle goes by; else None.
        self._estimator = FrictionEstimator(biped) if estimates else None
        self._gait_index = 0
        self._gait_parameters: list[np.ndarray] = []
        self._blending = False
        #: The friction a cautious adaptive reference has climbed to before any slide.
        self._climbed_mu = 0.0
        if self.adaptive is not None:
            assert isinstance(controller, (InputOutputLinearizing, OutputPD))
            self._parameter_maker = controller.parameters_for
            self._gait_parameters = [
                controller.parameters_for(*gait_.controller_gait()) for gait_ in self.adaptive.gaits
            ]
            self._blend = GaitBlend(biped, self.gait.phase_variable)
        self.observation_space = spaces.Box(low, high, dtype=np.float64)
        self._observation_low, self._observation_high = low, high
        #: The bounds a residual or torque action is clipped to, as arrays (a scalar bound is
        #: converted at every call).
        self._action_low, self._action_high = np.full(4, -1.0), np.full(4, 1.0)
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self._mu = self._friction_range[0]
        self._start_x = 0.0
        self._steps_walked = 0
        self._hip_x = 0.0
        self._episode_over: str | None = "call reset() before step()"

    # ----------------------------------------------------------------- the Gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        low, high = self._friction_range
        if options is not None and "friction" in options:  # other keys are not the env's
            friction = options["friction"]
            if not isinstance(friction, (int, float, np.floating, np.integer)):
                raise ValueError(f"options['friction'] must be a number, not {friction!r}")
            low = high = arguments.friction_range(float(friction))[0]
        self._mu = self._draw_friction(low, high)
        backend = self._backend
        backend.set_ground(FrictionField.of(self._mu, self._patches))
        if self._estimator is not None:
            self._estimator.reset()
        if self.adaptive is not None:
            # The start is a touchdown: with the oracle, the gait for the ground there; else
            # the lowest (see _adapt).
            ground = FrictionField.of(self._mu, self._patches).mu_at(0.0)
            self._climbed_mu = self.adaptive.levels[0]
            self._use_gait(
                self.adaptive.select(ground if self.adaptive_oracle else self._climbed_mu)
            )
            self._blending = False
            backend.controller_parameters = self._gait_parameters[self._gait_index]
        problem = "no attempt"
        for _ in range(20):
            try:
                q, qd, stance = self._start_state()
                start = backend.start_at_touchdown(q, qd, stance)
            except (ReturnMapFailed, ValueError) as error:  # this draw of the noise is no touchdown
                problem = str(error)
                continue
            if start.termination is None:
                break
            problem = str(start.termination_detail)
        else:
            raise NoConsistentStart(
                f"no consistent start found at mu = {self._mu} (reset seed {seed}) in 20 draws "
                f"of the start noise: {problem}"
            )
        features, task_values = self._physics.evaluate()
        self._start_x = self._hip_x = float(features.hip[0])
        self._steps_walked = 0
        self._episode_over = None
        self._speed_window.clear()
        snapshot = backend.snapshot()
        if self._estimator is not None:
            for impact in start.impacts:
                self._estimator.update_impact(*impact)
            self._estimate_friction(snapshot)
        observation = self._observation(task_values, snapshot)
        info = self._info(features, snapshot, None, events=start.events, reason=None)
        info["impact_loss"] = start.impact_loss  # the touchdown the episode starts with
        info.update(dict.fromkeys(REWARD_KEYS, 0.0))
        return observation, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._episode_over is not None:
            raise ResetNeeded(self._episode_over)
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(f"the action must have shape (4,), not {action.shape}")
        if not all_finite(action):
            raise ValueError(f"the action must be finite, got {action.tolist()}")
        # (np.clip costs 3x as much, and scalar bounds are converted at every call)
        action = np.minimum(np.maximum(action, self._action_low), self._action_high)
        scale = self.residual_scale if self.action_mode == "residual" else self._torque_limit
        result = self._backend.advance(self.control_period, scale * action)
        snapshot = self._backend.snapshot()
        features, task_values = self._physics.evaluate_at(
            snapshot.stance_leg, snapshot.q, snapshot.qd
        )
        if self._estimator is not None:
            for impact in result.impacts:  # (what the period's velocity jumps say, first)
                self._estimator.update_impact(*impact)
            if result.fastest_slide is not None:  # (then its fastest slide, then its end)
                self._estimator.update(*result.fastest_slide)
            self._estimate_friction(snapshot)
        if self.adaptive is not None and result.steps:
            self._adapt(snapshot)
        self._steps_walked += result.steps  # as hybrid.steps defines them
        progress = float(features.hip[0]) - self._hip_x
        self._hip_x = float(features.hip[0])
        reason = (
            result.termination
            if result.termination is not None
            else self._task.fall_reason(task_values[self._observed_size :].tolist())
        )
        terms = self._task.reward_terms(
            progress,
            result.positive_work,
            self.control_period,
            self._weight_n,
            average_speed_mps=self._speed_window.push(progress),
            terminated=reason is not None,
        )
        if reason is not None:
            self._episode_over = f"the episode has terminated ({reason}): call reset() first"
        reward = sum(map(terms.__getitem__, REWARD_KEYS))  # (map: no generator, once per step)
        info = self._info(features, snapshot, result, events=result.events, reason=reason)
        info.update(terms)
        if self.render_mode == "human":
            self.render()
        return self._observation(task_values, snapshot), reward, reason is not None, False, info

    def get_state(self) -> dict[str, Any]:
        """The env's full state: the physics backend's (the hybrid simulator's
        :class:`~..hybrid.SimulatorState`, or MuJoCo's ``mj_getState`` with the MuJoCo backend's
        bookkeeping), the episode's bookkeeping and the random generator, for planning,
        lookahead and MPC.

        ``set_state`` on this env, or on another made with the same arguments, continues the
        episode bit for bit. ``copy.deepcopy`` and pickling are built on it.
        """
        generator = self._np_random
        return {
            "physics": self._backend.get_state(),
            "mu": self._mu,
            "start_x": self._start_x,
            "hip_x": self._hip_x,
            "steps_walked": self._steps_walked,
            "episode_over": self._episode_over,
            "speed_window": self._speed_window.get_state(),
            "gait_index": self._gait_index,
            "climbed_mu": self._climbed_mu,
            "blending": self._blending,
            "gait_phase_range": self._physics.gait_phase_range,
            "friction_estimate": None if self._estimator is None else self._estimator.get_state(),
            "np_random": None if generator is None else generator.bit_generator.state,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state taken by :meth:`get_state`."""
        self._backend.set_state(state["physics"])
        self._mu, self._start_x, self._hip_x = state["mu"], state["start_x"], state["hip_x"]
        self._steps_walked, self._episode_over = state["steps_walked"], state["episode_over"]
        self._speed_window.set_state(state["speed_window"])
        if self.adaptive is not None:
            self._use_gait(state["gait_index"])  # (the backend restored its parameters)
        self._blending, self._climbed_mu = state["blending"], state["climbed_mu"]
        self._physics.gait_phase_range = state["gait_phase_range"]
        if self._estimator is not None:
            self._estimator.set_state(state["friction_estimate"])
        if state["np_random"] is not None:
            self._np_random = np.random.Generator(np.random.PCG64())
            self._np_random.bit_generator.state = state["np_random"]

    def __getstate__(self) -> dict[str, Any]:
        # EzPickle rebuilds the env from its arguments; the episode's state rides along.
        return {**EzPickle.__getstate__(self), "_episode_state": self.get_state()}

    def __setstate__(self, state: dict[str, Any]) -> None:
        episode = state.pop("_episode_state", None)
        EzPickle.__setstate__(self, state)
        if episode is not None:
            self.set_state(episode)

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() needs a render_mode: 'rgb_array' or 'human'")
            return None
        if self._renderer is None:
            model = self._physics.biped.mjmodel
            self._renderer = BipedRenderer(model, self.render_mode, *self._render_size)
        backend = self._backend
        snapshot = backend.snapshot()
        slipping = backend.foot_position(snapshot.stance_leg) if snapshot.domain == "slip" else None
        return self._renderer.render(snapshot.q, self._patches, slipping)

    @property
    def qpos(self) -> np.ndarray:
        """Generalised coordinates now, in MuJoCo's dof order (a copy; pose ``mjmodel`` with it)."""
        return np.array(self._backend.q, dtype=np.float64)

    @property
    def qvel(self) -> np.ndarray:
        """Generalised velocities now, in MuJoCo's dof order (a copy)."""
        return np.array(self._backend.qd, dtype=np.float64)

    @property
    def mjmodel(self):
        """The robot's compiled MuJoCo model (the one source of its geometry; do not modify)."""
        return self._physics.biped.mjmodel

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ----------------------------------------------------------------- internals

    def _draw_friction(self, low: float, high: float) -> float:
        """This episode's mu from ``[low, high]`` under ``friction_distribution``."""
        if high <= low:
            return low
        if self.friction_distribution == "log-uniform":
            return float(np.exp(self.np_random.uniform(np.log(low), np.log(high))))
        return float(self.np_random.uniform(low, high))

    def _start_state(self) -> tuple[np.ndarray, np.ndarray, str]:
        """The gait's pre-impact state, perturbed on the section, on a random stance leg."""
        gait, chart = self.gait, self._chart
        point = chart.chart(*gait.pre_impact, gait.stance_leg)
        noise = self.np_random.uniform(-1.0, 1.0, point.size) * self.reset_noise_scale
        chart.search_near(gait.pre_impact[0])
        q, qd = chart.state(point + noise)  # with the chart's stance leg down
        # Place the landing foot, the episode's first stance foot, at x = 0.
        q[0] -= self._physics.biped.evaluate(q, qd).feet[chart.labelling.swing_leg].position[0]
        legs = self._physics.biped.leg_names
        stance = legs[int(self.np_random.integers(2))]
        if stance != chart.labelling.stance_leg:  # mirror: the same stance-order state
            other = self._physics.biped.labellings[stance]
            q = other.to_mujoco(chart.labelling.to_stance(q))
            qd = other.to_mujoco(chart.labelling.to_stance(qd))
        return q, qd, stance

    def _estimate_friction(self, snapshot) -> None:
        """Update the robot's friction estimate from what the robot measures now: the state, its
        accelerations, the torques it applies (per motor) and which feet are down."""
        labelling = self._physics.biped.labellings[snapshot.stance_leg]
        torque = labelling.torques_to_mujoco(snapshot.torque)
        legs = (labelling.stance_leg, labelling.swing_leg)  # the order of foot_modes
        grounded = {
            leg: mode != "flight" for leg, mode in zip(legs, snapshot.foot_modes, strict=True)
        }
        assert self._estimator is not None
        self._estimator.update(snapshot.q, snapshot.qd, snapshot.qdd, torque, grounded)

    def _adapt(self, snapshot) -> None:
        """The adaptive reference after a control period in which a step began (steps as
        :mod:`slippery_biped_env.hybrid.steps` defines them): the gait for the step, from the
        period's last sample on.

        The choice waits for that sample, at most one control period after the touchdown,
        because the impact instant cannot tell whether the new stance foot will slide: by the
        period's end the estimate has seen it. With ``adaptive_oracle`` the gait is the one for
        the friction under the new stance foot. Otherwise it goes by the robot's estimate,
        cautiously. An episode starts as if on the lowest walkable mu of the library (the ice
        gait: on unknown ground, the one that cannot slide further than planned) and, until a
        foot has slid, climbs one walkable mu per step, since a step without a slide says the
        ground gave what the gait asked. Once a slide has measured mu, the gait is the one for
        the estimate: the measurement, raised by the force ratios of sticking feet (lower
        bounds), and replaced by the next slide's; but never one that needs less friction
        while the current gait still walks there, and, when the current gait no longer walks,
        the nearest gait down (:meth:`.AdaptiveGaits.select_from`).
        A measurement does not decay: only a slide tells that the ground has changed, and a
        drop shows itself at once as one.

        A switch is blended over the rest of its step (:class:`~slippery_biped_env.control.
        GaitBlend`): the new gait's constraints, reshaped to start from the current joint
        angles; the next step runs the gait itself."""
        assert self.adaptive is not None
        if self.adaptive_oracle:
            index = self.adaptive.select(snapshot.mu)
        else:
            assert self._estimator is not None
            if self._estimator.last_measurement is None:  # one rung up the walkable mus
                levels = self.adaptive.levels
                rung = min(levels.index(self._climbed_mu) + 1, len(levels) - 1)
                self._climbed_mu = levels[rung]
                index = self.adaptive.select(self._climbed_mu)
            else:  # (never down to a gait for less friction while this one walks)
                index = self.adaptive.select_from(self._gait_index, self._estimator.estimate)
        if index != self._gait_index:
            self._use_gait(index)
            alpha, p0, p1 = self._blend(
                *self.gait.controller_gait(), snapshot.stance_leg, snapshot.q
            )
            self._backend.controller_parameters = self._parameter_maker(alpha, p0, p1)
            self._physics.gait_phase_range = (p0, p1)
            self._blending = True
        elif self._blending:  # the blended step is over: the gait itself from here on
            self._backend.controller_parameters = self._gait_parameters[index]
            self._blending = False

    def _use_gait(self, index: int) -> None:
        """The adaptive reference's gait is ``index`` from now on (the caller sets the
        backend's parameters: the gait's own, or a blend into it)."""
        assert self.adaptive is not None
        self._gait_index = index
        self.gait = self.adaptive.gaits[index]
        self._physics.gait_phase_range = (self.gait.p0, self.gait.p1)

    def _observation(self, task_values: np.ndarray, snapshot) -> np.ndarray:
        """The observation: the task's (its first outputs, :meth:`.WalkingTask.outputs`), then
        what the policy is told of the friction, clipped to the observation space."""
        observation = task_values[: self._observed_size]  # (a view: the clip makes the copy)
        if self.observe_friction or self.observe_friction_estimate:
            friction: list[float] = [snapshot.mu] if self.observe_friction else []
            if self.observe_friction_estimate:
                assert self._estimator is not None
                friction.append(self._estimator.estimate)
            observation = np.concatenate([observation, friction])
        return np.minimum(np.maximum(observation, self._observation_low), self._observation_high)

    def _info(self, features, snapshot, result, *, events, reason) -> dict[str, Any]:
        flying = snapshot.domain == "flight"
        totals = snapshot.totals
        distance = float(features.hip[0]) - self._start_x
        mcot = mcot_plus(totals["positive_work"], self._mass_kg, self._gravity, distance)
        return StepInfo(
            {
                "x_position": float(features.hip[0]),
                "x_velocity": float(features.hip_velocity[0]),
                "domain": snapshot.domain,
                "stance_leg": snapshot.stance_leg,
                "mu": snapshot.mu,
                "events": events,
                "contact_force": np.zeros(2) if flying else snapshot.contact_forces[0],
                "contact_forces": snapshot.contact_forces,
                "foot_modes": snapshot.foot_modes,
                "torque": snapshot.torque,
                "reference_torque": snapshot.reference_torque
                if self.action_mode == "residual"
                else np.zeros(4),
                "motor_work": 0.0 if result is None else result.motor_work,
                "positive_work": 0.0 if result is None else result.positive_work,
                "friction_work": 0.0 if result is None else result.friction_work,
                "impact_loss": 0.0 if result is None else result.impact_loss,
                "energy": features.energy,
                "slip_distance": totals["slip_distance"],
                "steps_walked": self._steps_walked,
                "mcot_plus": mcot,
                "termination_reason": reason,
                **(
                    {}
                    if self._estimator is None
                    else {"friction_estimate": self._estimator.estimate}
                ),
                **({} if self.adaptive is None else {"gait": self.gait.name}),
            }
        )


def _check_sample_reading(estimates: bool, physics: str, reference_rate: float | None) -> None:
    """``friction_estimate_samples=True`` needs an estimate, samples and the exact contacts."""
    if not estimates:
        raise ValueError(
            "friction_estimate_samples=True changes how the robot's friction estimate reads the "
            "ground, and this env makes none: set observe_friction_estimate=True, or use an "
            "adaptive gait without adaptive_oracle"
        )
    if reference_rate is None:
        raise ValueError(
            "friction_estimate_samples=True reads the sampled reference's samples, and this env's "
            "reference is continuous: give a reference_rate (SlipperyBiped-v2 samples at 1 kHz)"
        )
    if physics != "hybrid":
        raise ValueError(
            f"friction_estimate_samples=True needs physics='hybrid' (not {physics!r}): the "
            "samples are the exact simulator's, whose slides have a definite start and end"
        )


def _fixed_timestep(physics: str) -> float | None:
    """s, the fixed timestep of a backend that has one (a sample period must be a whole number
    of them); the MuJoCo backend is imported only when it is used."""
    if physics != "mujoco":
        return None
    from slippery_biped_env.envs.mujoco_backend import SolverSettings

    return SolverSettings.timestep_s


def _local_arguments(scope: dict[str, Any]) -> dict[str, Any]:
    return {key: value for key, value in scope.items() if key not in ("self", "__class__")}
