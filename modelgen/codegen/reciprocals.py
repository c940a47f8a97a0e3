"""Divisions by run-time constants turned into multiplications by reciprocals made once.

After the split ``setup(p, dt) -> c`` / ``fast(x, y, c)`` (:func:`~modelgen.codegen.render.
split_parametric`), many divisions of the per-sample function divide by a value of c: a mass,
``dt`` times a gain, a determinant of the model. A divide costs 4 to 14 times a multiply (13
cycles of latency and 4.5 of throughput on Zen 3 in double; VDIV.F32 takes 14 cycles on a
Cortex-M4F, VMUL 1) and it is the floor of the SIMD lanes, so each such ``a / c_j`` becomes
``a * r_j`` with ``r_j = 1 / c_j`` a new value of c, computed once per run by setup.

``a * (1 / b)`` may differ from ``a / b`` in the last bit: the observer changes by an ulp per
division, within every tolerance against the NumPy oracle (which computes the model with its
own rounding anyway). Everything else is kept operation for operation, and the pair stays
self-consistent: the scalar core, the lanes and CasADi's own evaluation of
``fast(x, y, setup(p, dt))`` give the same bits. (The ECU export keeps its divisions:
:func:`modelgen.codegen.ecu_core._split` says why.)

CasADi cannot keep ``a * (1 / b)`` inside one expression graph (it folds it back into
``a / b``), which is why the reciprocal lives in c: for the per-sample function it is an input.
"""

from __future__ import annotations

from typing import Any

__all__ = ["hoist_reciprocals"]


def hoist_reciprocals(fast: Any, values: Any, c_input: int) -> tuple[list[Any], list[Any], Any]:
    """Rewrite the divisions of ``fast`` by c-only values as multiplications by reciprocals.

    Parameters
    ----------
    fast : casadi.Function
        SX, the per-sample function; its input ``c_input`` is the column c (n_c, 1).
    values : casadi.SX
        (n_c, 1): what setup computes for c, in terms of the setup's inputs.
    c_input : int
        Index of c among ``fast``'s inputs.

    Returns
    -------
    inputs : list of casadi.SX
        ``fast``'s inputs, c extended by one symbol per distinct divisor.
    outputs : list of casadi.SX
        ``fast``'s outputs in terms of ``inputs``.
    values : casadi.SX
        (n_c + n_r, 1): ``values`` and, for each new symbol, ``1 / divisor``.
    """
    import casadi as ca

    inputs = fast.sx_in()
    c = inputs[c_input]
    work: list[Any] = [None] * fast.sz_w()
    c_only: list[bool] = [False] * fast.sz_w()
    defined_at: list[int] = [-1] * fast.sz_w()
    outputs = [ca.SX(fast.sparsity_out(k)) for k in range(fast.n_out())]
    reciprocal: dict[int, Any] = {}  # instruction defining a divisor -> its reciprocal's symbol
    symbols: list[Any] = []
    reciprocals: list[Any] = []
    for k in range(fast.n_instructions()):
        op = fast.instruction_id(k)
        i, o = fast.instruction_input(k), fast.instruction_output(k)
        if op == ca.OP_OUTPUT:
            outputs[o[0]].nz[o[1]] = work[i[0]]
            continue
        if op == ca.OP_INPUT:
            value, only = inputs[i[0]].nz[i[1]], i[0] == c_input
        elif op == ca.OP_CONST:
            value, only = ca.SX(fast.instruction_constant(k)), True
        elif op == ca.OP_DIV and c_only[i[1]] and not c_only[i[0]]:
            key = defined_at[i[1]]
            if key not in reciprocal:
                reciprocal[key] = ca.SX.sym(f"r{len(symbols)}")
                symbols.append(reciprocal[key])
                reciprocals.append(1.0 / ca.substitute(work[i[1]], c, values))
            value, only = work[i[0]] * reciprocal[key], False
        elif len(i) == 2:
            value = ca.SX.binary(op, work[i[0]], work[i[1]])
            only = c_only[i[0]] and c_only[i[1]]
        else:
            value, only = ca.SX.unary(op, work[i[0]]), c_only[i[0]]
        work[o[0]], c_only[o[0]], defined_at[o[0]] = value, only, k
    inputs = list(inputs)
    inputs[c_input] = ca.vertcat(c, *symbols)
    return inputs, outputs, ca.vertcat(values, *reciprocals)
