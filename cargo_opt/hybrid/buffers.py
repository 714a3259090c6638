"""Evaluation of CasADi Functions on numpy arrays through CasADi's buffer interface (no DM conversions)."""

from __future__ import annotations

import casadi as ca
import numpy as np


class Evaluator:
    """Evaluates a CasADi Function on numpy arrays through its buffer interface.

    ``Function.call`` converts each numpy argument to a DM and each result
    back (per call, a cost comparable to integrating a short interval);
    the buffer interface reads and writes preallocated arrays in place.
    Arguments are given in the order of ``inputs`` (names), results come back
    as fresh arrays of the outputs' shapes, in the order of ``outputs``; the
    inputs not named are zero/empty. All used inputs and outputs must be dense.
    """

    def __init__(self, function: ca.Function, inputs: tuple[str, ...], outputs: tuple[str, ...]):
        self.function = function
        self.buffer, self.trigger = function.buffer()
        self.inputs = [self._bind(function.sparsity_in(name), self.buffer.set_arg, function.index_in(name))
                       for name in inputs]
        self.outputs = [self._bind(function.sparsity_out(name), self.buffer.set_res, function.index_out(name))
                        for name in outputs]
        # per input: a flat view (column-major order, for scalars and vectors) and a (rows × columns) view
        self._targets = [(array.reshape(-1), array.T) for array in self.inputs]

    @staticmethod
    def _bind(sparsity: ca.Sparsity, setter, index: int) -> np.ndarray:
        if not sparsity.is_dense():
            raise ValueError(f"buffer evaluation needs dense arguments, got {sparsity.dim()} with "
                             f"{sparsity.nnz()} nonzeros")
        array = np.zeros((sparsity.size2(), sparsity.size1()))  # CasADi stores column-major
        setter(index, memoryview(array))
        return array

    def __call__(self, *values) -> list[np.ndarray]:
        for (flat, matrix), value in zip(self._targets, values):
            if np.ndim(value) <= 1:
                flat[:] = value
            else:
                matrix[...] = value
        self.trigger()
        return [array.T.copy() for array in self.outputs]
