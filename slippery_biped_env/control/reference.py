"""The reference controller as a plain numeric function, for a physics backend that steps itself.

The hybrid simulator fuses the controller's CasADi expression into its compiled integrator. A
backend with its own integrator (MuJoCo) needs the same law as a function of the state alone:
:class:`ReferenceTorque` builds it from the *same* expression (``Controller.torque`` on a
:class:`~slippery_biped_env.hybrid.ControlContext`), one compiled function per stance leg,

    reference_torque(q, qd, p, mu, sigma, mode) -> u_ref (stance order, N m, unsaturated)

with ``mode`` the stance foot's contact mode: 0 sticking, 1 slipping in direction ``sigma``, 2 in
the air. PD on the outputs needs no dynamics; input-output linearisation inverts the affine
dynamics ``qdd = f + G u`` of that mode (stick, slip or flight), just as inside the hybrid
simulator's single-support domains. Saturation and the held input are the caller's.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from slippery_biped_env.dynamics import BipedDynamics, CompiledFunction
from slippery_biped_env.hybrid.contact import domain_dynamics
from slippery_biped_env.hybrid.controller import ControlContext, Controller
from slippery_biped_env.hybrid.domains import Domain

__all__ = ["STANCE_MODES", "ReferenceTorque"]

#: The ``mode`` input's values, by name.
STANCE_MODES = {"stick": 0, "slip": 1, "flight": 2}


class ReferenceTorque:
    """``u_ref`` of ``controller`` for either stance leg, compiled with :class:`CompiledFunction`.

    ``parameters`` are the controller's (``controller.default_parameters()`` unless given).
    """

    def __init__(
        self,
        biped: BipedDynamics,
        controller: Controller,
        parameters: np.ndarray | None = None,
        *,
        compile: bool = True,
    ):
        self.biped = biped
        self.parameters = (
            controller.default_parameters() if parameters is None else np.asarray(parameters)
        )
        if self.parameters.size != controller.parameter_count:
            raise ValueError(
                f"the controller takes {controller.parameter_count} parameters, "
                f"got {self.parameters.size}"
            )
        sym = biped.symbolic
        actuation = ca.DM(sym.B)
        params = ca.SX.sym("p", controller.parameter_count)
        mu, sigma, mode = ca.SX.sym("mu"), ca.SX.sym("sigma"), ca.SX.sym("mode")
        functions = []
        for stance_leg in biped.leg_names:
            labelling = biped.labellings[stance_leg]
            foot = sym.feet[stance_leg]
            sticking, slipping, flying = (
                domain_dynamics(
                    sym.D, sym.H, actuation, foot.jacobian, foot.jacobian_dot_qd, domain, mu, sigma
                )
                for domain in (Domain.STICK, Domain.SLIP_FORWARD, Domain.FLIGHT)
            )

            def select(field: str, sticking=sticking, slipping=slipping, flying=flying) -> ca.SX:
                grounded = ca.if_else(
                    mode < 0.5, getattr(sticking, field), getattr(slipping, field)
                )
                return ca.if_else(mode < 1.5, grounded, getattr(flying, field))

            order, act_order = labelling.dof_order, labelling.actuator_order
            context = ControlContext(
                dynamics=sym,
                labelling=labelling,
                domain=Domain.STICK,  # the kind only; IO reads the selected dynamics below
                q_mujoco=sym.q,
                qd_mujoco=sym.qd,
                q=sym.q[order],
                qd=sym.qd[order],
                drift=select("drift")[order],
                input_matrix=select("input_matrix")[order, act_order],
                mu=mu,
                slip_direction=sigma,
            )
            functions.append(
                ca.Function(
                    f"{biped.mjmodel_name}_{stance_leg}_reference_torque",
                    [sym.q, sym.qd, params, mu, sigma, mode],
                    [controller.torque(context, params)],
                    ["q", "qd", "p", "mu", "sigma", "mode"],
                    ["reference_torque"],
                )
            )
        phase = getattr(controller, "phase", "")
        name = f"{biped.mjmodel_name}_reference_{type(controller).__name__}_{phase}"
        compiled = CompiledFunction.bundle(functions, name, compile=compile)
        self._functions = dict(zip(biped.leg_names, compiled, strict=True))
        for function in compiled:
            function.arg.p[:] = self.parameters

    def __call__(
        self,
        stance_leg: str,
        q: np.ndarray,
        qd: np.ndarray,
        mu: float,
        mode: str = "stick",
        sigma: float = 1.0,
    ) -> np.ndarray:
        """u_ref in stance order (N m, before saturation); writes into bound buffers, no copies
        of the inputs beyond one assignment each."""
        function = self._functions[stance_leg]
        arg = function.arg
        arg.q[:], arg.qd[:] = q, qd
        arg.mu[:], arg.sigma[:], arg.mode[:] = mu, sigma, STANCE_MODES[mode]
        function.evaluate()
        return function.outputs[0].copy()
