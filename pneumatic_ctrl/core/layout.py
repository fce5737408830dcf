"""How blocks declare their states and outputs, and the closed loop's layout derived from them.

A block (the plant, a filter, a controller) declares each of its states once,
as a :class:`Signal` with a unit, a meaning, its initial value and the
absolute tolerance an adaptive solver should use for it. :class:`LoopLayout`
stacks the declarations of the blocks of a closed loop: the state vector of
the compiled engine, the state names of the python-control interconnection,
the solver tolerances and the initial state are all read from it, so none of
them is written by hand anywhere else.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Signal", "BlockStates", "LoopLayout"]


@dataclass(frozen=True)
class Signal:
    """A state or an output of a block.

    Parameters
    ----------
    name : str
        Name within the block (``"p1"``, ``"z_hat"``).
    unit : str
        SI unit (``"Pa"``, ``"m/s"``, ``"1"``).
    doc : str
        One-line meaning.
    initial : float
        Initial value of a state whose start does not depend on the bench
        (controller and observer states); blocks whose initial state does
        (the plant, the filters) give it through their own function.
    atol : float
        Absolute tolerance of the adaptive solver for this state, in its unit:
        a pressure of 5e5 Pa and a bristle deflection of 1e-5 m cannot share
        one.
    """

    name: str
    unit: str
    doc: str
    initial: float = 0.0
    atol: float = 1e-9


@dataclass(frozen=True)
class BlockStates:
    """The states of one named block of the loop, in its own order."""

    block: str
    states: tuple

    @property
    def names(self) -> tuple:
        return tuple(s.name for s in self.states)


@dataclass(frozen=True)
class LoopLayout:
    """The closed loop's state vector: the blocks' declared states, stacked in order.

    The interconnected python-control system names a state
    ``"<block>_<state>"``; :meth:`label` gives that name and :meth:`index`
    its place in the compiled engine's vector.
    """

    blocks: tuple

    @property
    def n_states(self) -> int:
        return sum(len(b.states) for b in self.blocks)

    def offset(self, block: str) -> int:
        """Index of the first state of ``block``."""
        start = 0
        for b in self.blocks:
            if b.block == block:
                return start
            start += len(b.states)
        raise KeyError(block)

    def index(self, block: str, state: str) -> int:
        """Index of one state in the stacked vector."""
        b = self._block(block)
        return self.offset(block) + b.names.index(state)

    def _block(self, block: str) -> BlockStates:
        for b in self.blocks:
            if b.block == block:
                return b
        raise KeyError(block)

    @property
    def labels(self) -> tuple:
        """``"<block>_<state>"`` for every state, as :func:`control.interconnect` names them."""
        return tuple(f"{b.block}_{s.name}" for b in self.blocks for s in b.states)

    @property
    def signals(self) -> tuple:
        """The :class:`Signal` of every state, in order."""
        return tuple(s for b in self.blocks for s in b.states)

    def atol(self) -> np.ndarray:
        """Per-state absolute tolerances for an adaptive solver."""
        return np.array([s.atol for s in self.signals])

    def block_of(self, label: str) -> tuple:
        """``(block, state)`` of an interconnect label such as ``"filter_v_v_f_dot"``."""
        for b in self.blocks:
            for s in b.states:
                if label == f"{b.block}_{s.name}":
                    return b.block, s.name
        raise KeyError(label)
