"""A nonlinear program built from small blocks, with exact derivatives assembled per block.

A collocation NLP repeats the same few functions at every node and interval of the mesh: the
equation of motion at a node, the Hermite-Simpson defects of an interval. Handed to CasADi as one
expression, its Hessian of the Lagrangian is found by colouring the whole problem, and the
variables that every node shares (the virtual constraints' ``alpha``, the phase durations) couple
all the nodes, so colouring needs dozens of directions, each a sweep over the whole mesh; expanded
to scalar form first, the Hessian is generated node by node (4 s for a sticky gait).

:class:`SeparableNLP` avoids both. Each constraint block is one CasADi SX function of one
instance's variables, evaluated at every instance by ``Function.map``; its Jacobian and the
Hessian of ``lambda^T c`` are generated once, for one instance, and their values are scattered
into the program's sparse Jacobian and Hessian by constant assembly matrices. Setting up a gait
problem then costs a few tenths of a second, and each IPOPT iteration evaluates the derivatives
of a 65-node mesh in a few milliseconds.

Variables are numbered as they are declared (:meth:`variable` returns an integer array of their
indices, in the shape asked for), so a block's instances are described by index arrays: column
``k`` of each argument's array holds the variables of instance ``k``. A variable may appear in
every instance (as ``alpha`` does); its contributions are summed.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["SeparableNLP"]


@dataclass(frozen=True)
class _Block:
    """One SX function of one instance's variables, at ``indices.shape[1]`` instances."""

    function: ca.Function  # (a) -> c, a = the instance's variables stacked, c a column
    indices: np.ndarray  # (len(a), instances): which variables form each instance's a
    lower: np.ndarray  # (len(c), instances)
    upper: np.ndarray

    @property
    def instances(self) -> int:
        return int(self.indices.shape[1])

    @property
    def outputs(self) -> int:
        return int(self.function.size1_out(0))


class SeparableNLP:
    """Variables, constraint blocks and cost blocks; :meth:`solver` makes the IPOPT solver."""

    def __init__(self) -> None:
        self._size = 0
        self._blocks: list[_Block] = []
        self._costs: list[_Block] = []
        self._lower_x: list[float] = []
        self._upper_x: list[float] = []

    # ----------------------------------------------------------------- declaring

    @property
    def size(self) -> int:
        """How many variables are declared."""
        return self._size

    def variable(
        self, *shape: int, lower: float | np.ndarray = -np.inf, upper: float | np.ndarray = np.inf
    ) -> np.ndarray:
        """New variables, with simple bounds (broadcast to ``shape``); returns their indices."""
        count = int(np.prod(shape)) if shape else 1
        indices = np.arange(self._size, self._size + count).reshape(shape)
        self._size += count
        self._lower_x.extend(np.broadcast_to(lower, shape).ravel().tolist())
        self._upper_x.extend(np.broadcast_to(upper, shape).ravel().tolist())
        return indices

    def bound(
        self,
        indices: np.ndarray,
        lower: float | np.ndarray = -np.inf,
        upper: float | np.ndarray = np.inf,
    ) -> None:
        """Tighten the simple bounds of declared variables (the tighter of old and new holds)."""
        flat = np.asarray(indices).ravel()
        low = np.broadcast_to(lower, np.shape(indices)).ravel()
        high = np.broadcast_to(upper, np.shape(indices)).ravel()
        for i, a, b in zip(flat, low, high, strict=True):
            self._lower_x[i] = max(self._lower_x[i], float(a))
            self._upper_x[i] = min(self._upper_x[i], float(b))

    def subject_to(
        self,
        function: ca.Function,
        arguments: list[np.ndarray],
        lower: float | np.ndarray = 0.0,
        upper: float | np.ndarray = 0.0,
    ) -> None:
        """``lower <= function(*arguments) <= upper`` at every instance.

        ``function`` is an SX function with one column output; ``arguments`` holds one index array
        per input, of shape ``(input size, instances)``, or ``(input size,)`` for the same
        variables at every instance. ``lower`` and ``upper`` broadcast to ``(outputs, instances)``.
        """
        self._blocks.append(self._block(function, arguments, lower, upper))

    def minimize(self, function: ca.Function, arguments: list[np.ndarray]) -> None:
        """Add ``sum over instances of function(*arguments)`` (a scalar SX function) to the cost."""
        if function.size1_out(0) != 1:
            raise ValueError(f"a cost block returns a scalar, {function.name()} does not")
        self._costs.append(self._block(function, arguments, 0.0, 0.0))

    def _block(self, function, arguments, lower, upper) -> _Block:
        if function.n_out() != 1:
            raise ValueError(f"a block has one output, {function.name()} has {function.n_out()}")
        if function.n_in() != len(arguments):
            raise ValueError(
                f"{function.name()} takes {function.n_in()} arguments, not {len(arguments)}"
            )
        instances = max((a.shape[1] for a in arguments if np.ndim(a) == 2), default=1)
        columns = []
        for i, argument in enumerate(arguments):
            argument = np.asarray(argument, dtype=int)
            if argument.ndim == 1:
                argument = np.repeat(argument[:, None], instances, axis=1)
            if argument.shape != (function.numel_in(i), instances):
                raise ValueError(
                    f"{function.name()}'s input {function.name_in(i)} needs "
                    f"({function.numel_in(i)}, {instances}) indices, not {argument.shape}"
                )
            columns.append(argument)
        indices = np.vstack(columns)
        # One SX function of the stacked instance vector: its derivatives are then plain blocks.
        stacked = ca.SX.sym("a", indices.shape[0])
        parts, start = [], 0
        for i in range(function.n_in()):
            size = function.numel_in(i)
            parts.append(ca.reshape(stacked[start : start + size], function.size_in(i)))
            start += size
        output = ca.vec(function(*parts))
        flat = ca.Function(function.name(), [stacked], [output])
        shape = (flat.size1_out(0), instances)
        return _Block(
            flat,
            indices,
            np.broadcast_to(np.asarray(lower, dtype=float), shape).copy(),
            np.broadcast_to(np.asarray(upper, dtype=float), shape).copy(),
        )

    # ----------------------------------------------------------------- assembling

    def bounds(self) -> dict[str, np.ndarray]:
        """``lbx``, ``ubx``, ``lbg`` and ``ubg`` for the solver call."""
        return {
            "lbx": np.array(self._lower_x),
            "ubx": np.array(self._upper_x),
            "lbg": np.concatenate([b.lower.T.ravel() for b in self._blocks]),
            "ubg": np.concatenate([b.upper.T.ravel() for b in self._blocks]),
        }

    def solver(self, name: str, options: dict) -> ca.Function:
        """IPOPT on this program, with the assembled derivatives as its ``jac_g``, ``grad_f``
        and (unless ``options`` asks for a limited-memory Hessian) ``hess_lag``."""
        x, p = ca.MX.sym("x", self._size), ca.MX.sym("p", 0)
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", sum(b.outputs * b.instances for b in self._blocks))
        values = [self._gather(x, b) for b in self._blocks]
        g = ca.vertcat(
            *[
                ca.vec(b.function.map(b.instances)(a))
                for b, a in zip(self._blocks, values, strict=True)
            ]
        )
        cost_values = [self._gather(x, b) for b in self._costs]
        f = sum(
            (
                ca.sum2(b.function.map(b.instances)(a))
                for b, a in zip(self._costs, cost_values, strict=True)
            ),
            ca.MX(0),
        )
        jacobian = self._jacobian(values)
        gradient = ca.densify(self._gradient(cost_values))  # IPOPT reads a dense gradient
        oracle = ca.Function("nlp", [x, p], [f, g], ["x", "p"], ["f", "g"])
        derivatives = {
            "jac_g": ca.Function("nlp_jac_g", [x, p], [g, jacobian], ["x", "p"], ["g", "jac_g_x"]),
            "grad_f": ca.Function(
                "nlp_grad_f", [x, p], [f, gradient], ["x", "p"], ["f", "grad_f_x"]
            ),
        }
        ipopt = options.get("ipopt", {})
        if ipopt.get("hessian_approximation", "exact") == "exact":
            hessian = self._hessian(values, cost_values, lam_f, lam_g)
            derivatives["hess_lag"] = ca.Function(
                "nlp_hess_l",
                [x, p, lam_f, lam_g],
                [hessian],
                ["x", "p", "lam_f", "lam_g"],
                ["triu_hess_gamma_x_x"],
            )
        return ca.nlpsol(name, "ipopt", oracle, {**options, **derivatives})

    def _gather(self, x: ca.MX, block: _Block) -> ca.MX:
        """The instances' variables as a matrix, one column per instance."""
        rows = block.indices.shape[0]
        return ca.reshape(x[block.indices.T.ravel().tolist()], rows, block.instances)

    def _jacobian(self, values: list[ca.MX]) -> ca.MX:
        rows, cols, pieces, offset = [], [], [], 0
        for block, value in zip(self._blocks, values, strict=True):
            a = ca.SX.sym("a", block.indices.shape[0])
            local = ca.Function(
                f"{block.function.name()}_jacobian", [a], [ca.jacobian(block.function(a), a)]
            )
            r, c = (np.array(v) for v in local.sparsity_out(0).get_triplet())
            k = np.arange(block.instances)[:, None]
            rows.append((offset + k * block.outputs + r[None, :]).ravel())
            cols.append(block.indices[c[None, :], k].ravel())
            pieces.append(ca.vec(local.map(block.instances)(value).nz[:]))
            offset += block.outputs * block.instances
        return self._assemble(
            np.concatenate(rows), np.concatenate(cols), pieces, (offset, self._size)
        )

    def _gradient(self, values: list[ca.MX]) -> ca.MX:
        rows, cols, pieces = [], [], []
        for block, value in zip(self._costs, values, strict=True):
            a = ca.SX.sym("a", block.indices.shape[0])
            local = ca.Function(
                f"{block.function.name()}_gradient", [a], [ca.gradient(block.function(a), a)]
            )
            k = np.arange(block.instances)[:, None]
            r = np.arange(block.indices.shape[0])
            rows.append(block.indices[r[None, :], k].ravel())
            cols.append(np.zeros(r.size * block.instances, dtype=int))
            pieces.append(ca.vec(local.map(block.instances)(value)))
        return self._assemble(np.concatenate(rows), np.concatenate(cols), pieces, (self._size, 1))

    def _hessian(self, values, cost_values, lam_f: ca.MX, lam_g: ca.MX) -> ca.MX:
        """The upper triangle of the Hessian of ``lam_f f + lam_g^T g``, block by block."""
        terms, offset = [], 0
        for block, value in zip(self._blocks, values, strict=True):
            size = block.outputs * block.instances
            weights = ca.reshape(lam_g[offset : offset + size], block.outputs, block.instances)
            terms.append((block, value, weights))
            offset += size
        for block, value in zip(self._costs, cost_values, strict=True):
            terms.append((block, value, ca.repmat(lam_f, 1, block.instances)))
        rows, cols, pieces = [], [], []
        for block, value, weights in terms:
            a = ca.SX.sym("a", block.indices.shape[0])
            weight = ca.SX.sym("w", block.outputs)
            hessian = ca.hessian(ca.dot(weight, block.function(a)), a)[0]
            if hessian.nnz() == 0:  # a linear block
                continue
            local = ca.Function(f"{block.function.name()}_hessian", [a, weight], [hessian])
            r, c = (np.array(v) for v in local.sparsity_out(0).get_triplet())
            k = np.arange(block.instances)[:, None]
            global_r, global_c = block.indices[r[None, :], k], block.indices[c[None, :], k]
            keep = (global_r <= global_c).ravel()  # the full local Hessian folds onto the upper
            nonzeros = ca.vec(local.map(block.instances)(value, weights).nz[:])
            rows.append(global_r.ravel()[keep])
            cols.append(global_c.ravel()[keep])
            pieces.append(nonzeros[np.flatnonzero(keep).tolist()])
        return self._assemble(
            np.concatenate(rows), np.concatenate(cols), pieces, (self._size, self._size)
        )

    @staticmethod
    def _assemble(
        rows: np.ndarray, cols: np.ndarray, pieces: list[ca.MX], shape: tuple[int, int]
    ) -> ca.MX:
        """The sparse matrix whose (rows[i], cols[i]) entry sums the i-th of the pieces' values."""
        values = ca.vertcat(*pieces)
        sparsity = ca.Sparsity.triplet(shape[0], shape[1], rows.tolist(), cols.tolist())
        # Map every (row, col) pair onto its nonzero in the assembled pattern (duplicates sum).
        order = np.lexsort((rows, cols))  # column-major, as CasADi stores nonzeros
        position = np.empty(rows.size, dtype=int)
        pairs = np.stack([cols[order], rows[order]], axis=1)
        distinct = np.ones(rows.size, dtype=bool)
        distinct[1:] = np.any(pairs[1:] != pairs[:-1], axis=1)
        position[order] = np.cumsum(distinct) - 1
        scatter = ca.DM(
            ca.Sparsity.triplet(
                sparsity.nnz(), rows.size, position.tolist(), list(range(rows.size))
            ),
            1.0,
        )
        return ca.MX(sparsity, ca.mtimes(scatter, values))
