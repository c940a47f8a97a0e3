"""Convert SymPy expressions to CasADi SX by walking the expression tree.

``lambdify`` is not safe here: it turns ``sign``/``Piecewise``/``Max`` into Python ``if``
statements that fail on SX, and any fallback to ``math.*`` silently yields NaN. This converter
maps each SymPy node type to its CasADi counterpart, converts every distinct subexpression once
(a memo keyed by the SymPy node, so shared subtrees stay shared in the SX graph) and raises
:class:`ConversionError` on any node type it does not know.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

from modelgen.errors import SpecError


class ConversionError(SpecError):
    """A SymPy expression holds a node the converter does not map to CasADi."""


class SympyToCasadi:
    """A converter bound to a mapping of SymPy symbols to CasADi expressions.

    Parameters
    ----------
    symbols : mapping of sympy.Symbol to casadi.SX
        Every free symbol of the converted expressions must be a key.
    """

    def __init__(self, symbols: Mapping[Any, Any]) -> None:
        import casadi as ca
        import sympy as sp

        self._ca, self._sp = ca, sp
        self._memo: dict[Any, Any] = dict(symbols)
        self._functions: dict[type, Callable[[Any], Any]] = {
            sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan,
            sp.asin: ca.asin, sp.acos: ca.acos, sp.atan: ca.atan,
            sp.sinh: ca.sinh, sp.cosh: ca.cosh, sp.tanh: ca.tanh,
            sp.exp: ca.exp, sp.log: ca.log, sp.Abs: ca.fabs, sp.sign: ca.sign,
            sp.floor: ca.floor, sp.ceiling: ca.ceil,
        }
        self._relations: dict[type, Callable[[Any, Any], Any]] = {
            sp.StrictLessThan: lambda a, b: a < b,
            sp.LessThan: lambda a, b: a <= b,
            sp.StrictGreaterThan: lambda a, b: a > b,
            sp.GreaterThan: lambda a, b: a >= b,
            sp.Equality: lambda a, b: a == b,
            sp.Unequality: lambda a, b: a != b,
        }

    def __call__(self, expr: Any) -> Any:
        """Convert one SymPy expression (or a Matrix, to an SX matrix of the same shape)."""
        sp, ca = self._sp, self._ca
        if isinstance(expr, sp.MatrixBase):
            out = ca.SX(*expr.shape)
            for i in range(expr.shape[0]):
                for j in range(expr.shape[1]):
                    out[i, j] = self(expr[i, j])
            return out
        expr = sp.sympify(expr)
        # Iterative post-order walk: deep trees must not hit Python's recursion limit.
        stack: list[tuple[Any, bool]] = [(expr, False)]
        while stack:
            node, ready = stack.pop()
            if node in self._memo:
                continue
            children = self._children(node)
            if not ready and children:
                stack.append((node, True))
                stack.extend((a, False) for a in children if a not in self._memo)
                continue
            self._memo[node] = self._convert_node(node)
        return self._memo[expr]

    def _children(self, node: Any) -> tuple[Any, ...]:
        if node.is_Number:
            return ()
        if isinstance(node, self._sp.Piecewise):  # (expr, cond) pairs: convert both parts
            return tuple(part for pair in node.args for part in pair)
        return node.args

    def _convert_node(self, node: Any) -> Any:
        sp, ca = self._sp, self._ca
        if node.is_Number or node in (sp.pi, sp.E):
            if not node.is_real:
                raise ConversionError(f"cannot convert the non-real number {node} to CasADi")
            return ca.SX(float(node))
        if node is sp.true or node is sp.false:
            return ca.SX(1.0 if node is sp.true else 0.0)
        if node.is_Symbol:
            raise ConversionError(f"symbol {node} has no CasADi counterpart (not bound)")
        if isinstance(node, sp.Piecewise):  # its args are (expr, cond) pairs, not memo keys
            return self._piecewise(node)
        args = [self._memo[a] for a in node.args]
        if isinstance(node, sp.Add):
            return _sum(args)
        if isinstance(node, sp.Mul):
            out = args[0]
            for a in args[1:]:
                out = out * a
            return out
        if isinstance(node, sp.Pow):
            return self._power(node, args[0])
        if type(node) in self._functions:
            return self._functions[type(node)](args[0])
        if isinstance(node, sp.atan2):
            return ca.atan2(args[0], args[1])
        if isinstance(node, sp.Min | sp.Max):
            combine = ca.fmin if isinstance(node, sp.Min) else ca.fmax
            out = args[0]
            for a in args[1:]:
                out = combine(out, a)
            return out
        if type(node) in self._relations:
            return self._relations[type(node)](args[0], args[1])
        if isinstance(node, sp.And | sp.Or):
            combine = ca.logic_and if isinstance(node, sp.And) else ca.logic_or
            out = args[0]
            for a in args[1:]:
                out = combine(out, a)
            return out
        if isinstance(node, sp.Not):
            return ca.logic_not(args[0])
        raise ConversionError(
            f"no CasADi mapping for SymPy node {type(node).__name__} in {node}; supported: "
            "Add, Mul, Pow, numbers, symbols, trigonometric/hyperbolic, exp, log, Abs, sign, "
            "floor, ceiling, atan2, Min, Max, relations, And, Or, Not, Piecewise"
        )

    def _power(self, node: Any, base: Any) -> Any:
        ca, exponent = self._ca, node.exp
        if exponent.is_Integer:
            n = int(exponent)
            if n == -1:
                return 1 / base
            return ca.constpow(base, n) if n >= 0 else 1 / ca.constpow(base, -n)
        if exponent == self._sp.Rational(1, 2):
            return ca.sqrt(base)
        if exponent == self._sp.Rational(-1, 2):
            return 1 / ca.sqrt(base)
        return ca.power(base, self._memo[exponent])

    def _piecewise(self, node: Any) -> Any:
        ca = self._ca
        # Built from the last branch backwards; a final condition that is not True is a
        # Piecewise undefined somewhere, which CasADi cannot represent: refuse it.
        (last_expr, last_cond), *_ = reversed(node.args)
        if last_cond is not self._sp.true:
            raise ConversionError(f"Piecewise without a final True branch: {node}")
        out = self._memo[last_expr]
        for expr, cond in reversed(node.args[:-1]):
            out = ca.if_else(self._memo[cond], self._memo[expr], out)
        return out


def _sum(terms: Iterable[Any]) -> Any:
    terms = list(terms)
    out = terms[0]
    for t in terms[1:]:
        out = out + t
    return out
