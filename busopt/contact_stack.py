"""halfcar4's stacks in contact: matrix products while both tyres touch the road, the flat tail in
closed form, and the members that lift off re-run through the model's own (clipped) equations.

:class:`ContactStackedBatch` is what :func:`stacked_batch` evaluates for a nonsmooth
model with affine in-contact equations (:data:`busopt.stack.CONTACT_PATH`). Its stacks integrate
the crossing's head (every phase but the flat tail, :func:`busopt.flat_tail.flat_tail_start`) as
matrix products and return their final states, from which :mod:`busopt.flat_tail` solves the tail
exactly (:data:`busopt.stack.EXACT_TAIL`). A member whose contact demand, refined between samples,
falls below :data:`busopt.stack.LIFT_OFF_MARGIN` of its static tyre load anywhere is re-run clipped
through the head; its tail is then again exact if both wheels stay on the road along it (there the
clipped equations are the in-contact ones), else clipped too, from the head's final states.
Measured (idle-ish, load 3-5): a 77-speed scan of the city bus over the 75 mm round-top 0.13 ->
0.075 s CPU; the Yutong's lifted members bounce on along the tail (undamped), so they gain less.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from . import stack
from .flat_tail import flat_tail_start, propagate, tail_matrices
from .models import get_model
from .models.common import unpack
from .peaks import hermite_max
from .threads import mapped
from .stack import (StackedBatch, affine_chain, own_chain, affine_matrices, contact_rows, member_order, plan,
                    stacked_crossing_function, step_key)

__all__ = ["stacked_head_function", "stacked_tail_function", "phase_runs", "ContactStackedBatch", "stack_small",
           "stacked_batch"]


@functools.lru_cache(maxsize=None)
def stacked_head_function(model_name: str, structure: tuple, key: tuple, size: int, rows: tuple,
                          in_contact: bool) -> ca.Function:
    """:func:`stacked_crossing_function` with the state at the end: ``(bus, v, road) -> (Y,
    X_end)``, ``X_end`` (n_states size) member after member; the head of a crossing whose flat tail
    :mod:`busopt.flat_tail` solves in closed form (``in_contact``: the affine in-contact
    equations, else the model's own)."""
    chain = affine_chain if in_contact else (lambda *args: own_chain(*args[:-1]))
    bus, speed, road, blocks, state = chain(model_name, structure, key, size, rows, in_contact)
    Y = ca.densify(ca.horzcat(*blocks))
    return ca.Function("stacked_head", [bus, speed, road], [Y, ca.densify(state)], ["bus", "v", "road"], ["y", "x"])


@functools.lru_cache(maxsize=None)
def stacked_tail_function(model_name: str, structure: tuple, key: tuple, size: int, rows: tuple) -> ca.Function:
    """:func:`stacked_crossing_function` through the model's own equations from given states:
    ``(bus, v, road, X0) -> Y``, ``X0`` (n_states x size); the flat tail of a crossing whose
    head ran before (:meth:`ContactStackedBatch._clipped`)."""
    X0 = ca.MX.sym("X0", len(get_model(model_name).states), size)
    bus, speed, road, blocks, _ = own_chain(model_name, structure, key, size, rows, X0)
    Y = ca.densify(ca.horzcat(*blocks))
    return ca.Function("stacked_tail", [bus, speed, road, X0], [Y], ["bus", "v", "road", "x0"], ["y"])


def phase_runs(structure: tuple, road: np.ndarray) -> tuple[np.ndarray, list]:
    """Sample positions of the front wheel [m] and the runs of samples of each phase, from a
    crossing's ``structure`` and road vector (each phase's block starts with its ``x0, x1``)."""
    xs, runs, i, first = [], [], 0, 0
    for front, rear, n in structure:
        xs.append(np.linspace(road[i], road[i + 1], n))
        runs.append(slice(first, first + n))
        i, first = i + 4 + front.n_params + rear.n_params, first + n
    return np.concatenate(xs), runs


class ContactStackedBatch:
    """Stacks of a nonsmooth model integrated in contact (matrix products: :func:`affine_matrices`
    with ``in_contact``), and the members whose contact demand does not stay above
    :data:`busopt.stack.LIFT_OFF_MARGIN` of the static tyre load re-run through the model's own equations
    (:func:`own_chain`, one output interval per step): what :class:`StackedBatch` does, faster.
    ``lifted`` counts the distinct members the last call re-ran."""

    def __init__(self, model_name: str, structure: tuple, key: tuple, size: int, rows: tuple, n_stacks: int,
                 threads: int, build_lock):
        self.model, self.structure, self.rows = get_model(model_name), structure, rows
        self._clipped_args = (model_name, structure, key, rows, threads)
        contact = contact_rows(model_name)
        wide = tuple(sorted(set(rows) | set(contact)))
        #: The flat tail's first phase (:func:`busopt.flat_tail.flat_tail_start`) while :data:`busopt.stack.EXACT_TAIL`.
        self.head = flat_tail_start(structure) if stack.EXACT_TAIL else len(structure)
        if self.head < len(structure):
            fn = stacked_head_function(model_name, structure[: self.head], key, size, wide, True)
            self._split = sum(4 + f.n_params + r.n_params for f, r, _ in structure[: self.head])
        else:
            fn = stacked_crossing_function(model_name, structure, key, size, wide, True)
        self.stacks = StackedBatch(fn, size, n_stacks, threads)
        self.wide, self.keep, self.demand = wide, [wide.index(r) for r in rows], [wide.index(r) for r in contact]
        self.size, self.n_stacks, self.n_rows = size, n_stacks, len(rows)
        self.n_samples = sum(n for _, _, n in structure)
        self.build_lock, self.lifted = build_lock, 0

    def __call__(self, buses: np.ndarray, speeds: np.ndarray, road: np.ndarray, members: np.ndarray) -> np.ndarray:
        """``Y[row, slot, sample]`` of the columns ``members``, as :meth:`StackedBatch.__call__`."""
        Y = self.affine(buses, speeds, road, members)
        lifted = np.flatnonzero(self.lifts_off(Y, buses[:, members], speeds[members], road))
        out = Y[self.keep]
        self.lifted = np.unique(members[lifted]).size
        if lifted.size:
            out[:, lifted] = self._clipped(buses, speeds, road, members[lifted])
        return out

    def affine(self, buses: np.ndarray, speeds: np.ndarray, road: np.ndarray, members: np.ndarray) -> np.ndarray:
        """``Y[wide row, slot, sample]`` of every member held in contact: the stacks (through the
        head), the flat tail in closed form from their final states (:meth:`_tail`)."""
        if self.head == len(self.structure):
            return self.stacks(buses, speeds, road, members)
        Y, X = self.stacks.evaluate(buses, speeds, road[: self._split], members)
        return np.concatenate([Y, self._tail(buses[:, members], speeds[members], road, X)], axis=2)

    def _tail(self, buses: np.ndarray, speeds: np.ndarray, road: np.ndarray, X: np.ndarray) -> np.ndarray:
        """``Y[wide row, k, tail sample]`` of the flat tail in contact, in closed form
        (:func:`busopt.flat_tail.propagate`), from the states ``X[k, state]`` at its start."""
        fn, J_sparsity, C_sparsity = affine_matrices(self._clipped_args[0], self.wide, True)
        blocks, i = [], self._split
        for front, rear, n in self.structure[self.head :]:
            ell = np.full((1, speeds.size), road[i + 1] - road[i])
            # called on K columns, the member's function is mapped over them
            J, g, C, d = tail_matrices(fn(buses, speeds[None, :], ell), J_sparsity, C_sparsity)
            states = propagate(J, g, X, n)  # (k, state, sample)
            blocks.append((C @ states + d[:, :, None]).transpose(1, 0, 2))
            X, i = states[:, :, -1], i + 4 + front.n_params + rear.n_params
        return np.concatenate(blocks, axis=2)

    def lifts_off(self, Y: np.ndarray, buses: np.ndarray, speeds: np.ndarray, road: np.ndarray, first: int = 0):
        """Per slot of ``Y`` (the in-contact rows of phases ``first`` on): True where a contact demand,
        refined between samples, falls below :data:`busopt.stack.LIFT_OFF_MARGIN` of its static tyre load
        (``buses`` and ``speeds`` the slots')."""
        n = len(self.demand) // 2
        x, runs = phase_runs(self.structure, road)
        skip = runs[first].start
        x, runs = x[skip:], [slice(r.start - skip, r.stop - skip) for r in runs[first:]]
        t = x[None, :] / speeds[:, None]
        demand, rate = Y[self.demand[:n]], Y[self.demand[n:]]
        least = -hermite_max(t, -demand, -rate, runs)  # (axle, slot)
        static = np.array(self.model.static_tyre_loads(unpack(self.model, buses)), dtype=float)
        return np.any(least < stack.LIFT_OFF_MARGIN * static, axis=0)

    def _clipped(self, buses: np.ndarray, speeds: np.ndarray, road: np.ndarray, columns: np.ndarray) -> np.ndarray:
        """``Y[row, k, sample]`` of the columns ``columns`` through the model's own equations; with a
        flat tail, the head so and the tail in closed form for the members in contact all along it
        (there the clipped equations are the in-contact ones), the rest whole."""
        unique, inverse = np.unique(columns, return_inverse=True)
        B, V = buses[:, unique], speeds[unique]
        if self.head == len(self.structure):
            return self._clipped_run(B, V, road, self.structure, self.rows)[0][:, np.ravel(inverse)]
        Y, X = self._clipped_run(B, V, road[: self._split], self.structure[: self.head], self.rows)
        tail = self._tail(B, V, road, X)
        again = np.flatnonzero(self.lifts_off(tail, B, V, road, self.head))
        own = np.concatenate([Y, tail[self.keep]], axis=2)
        if again.size:  # a wheel leaves the road on the tail: the tail clipped too, from the head's states
            own[:, again, Y.shape[2] :] = self._clipped_run(B[:, again], V[again], road[self._split :],
                                                           self.structure[self.head :], self.rows, X[again])[0]
        return own[:, np.ravel(inverse)]

    def _clipped_run(self, buses, speeds, road, structure, rows, initial=None) -> tuple:
        """``(Y[row, k, sample], X_end[k, state] or None)`` of every column through the model's own
        equations on the phases ``structure`` (its part of ``road``): the head of the crossing
        (with its final states), its tail from the states ``initial[k, state]``, or all of it."""
        model_name, _, key, _, threads = self._clipped_args
        size, n_stacks = plan(speeds.size, threads)
        slots = member_order(step_key(model_name, buses, speeds), size, n_stacks, threads)
        part = "whole" if structure == self.structure else "head" if initial is None else "tail"
        with self.build_lock:
            batch = _clipped_batch(model_name, structure, key, size, rows, n_stacks, threads, part)
        Y, X = batch.evaluate(buses, speeds, road, slots, initial)
        own = np.empty((len(rows), speeds.size, Y.shape[2]))
        own[:, slots] = Y
        if X is None:
            return own, None
        state = np.empty((speeds.size, X.shape[1]))
        state[slots] = X
        return own, state


@mapped
@functools.lru_cache(maxsize=32)
def _clipped_batch(model_name: str, structure: tuple, key: tuple, size: int, rows: tuple, n_stacks: int, threads: int,
                   part: str = "whole"):
    """The clipped stacks of a crossing's ``part``: ``whole``, ``head`` (with the final states) or
    ``tail`` (from given states)."""
    fn = {"whole": stacked_crossing_function, "tail": stacked_tail_function,
          "head": lambda *args: stacked_head_function(*args, False)}[part](model_name, structure, key, size, rows)
    return StackedBatch(fn, size, n_stacks, threads)


def stack_small(model_name: str) -> bool:
    """True when a batch of any size is best stacked: a model with an affine in-contact path (while
    :data:`CONTACT_PATH` and :data:`busopt.stack.EXACT_TAIL`), whose one-crossing function integrates the clipped
    equations, tail included."""
    return stack.CONTACT_PATH and stack.EXACT_TAIL and bool(contact_rows(model_name))


def stacked_batch(model_name: str, structure: tuple, key: tuple, size: int, rows: tuple, n_stacks: int, threads: int,
                  build_lock):
    """The evaluator of ``n_stacks`` stacks of ``size`` on ``threads``: a :class:`ContactStackedBatch`
    for a model with an affine in-contact path (while :data:`busopt.stack.CONTACT_PATH`), else a
    :class:`StackedBatch`. Built under ``build_lock`` by the caller; cached."""
    return _stacked_batch(model_name, structure, key, size, rows, n_stacks, threads, build_lock,
                          stack.CONTACT_PATH and bool(contact_rows(model_name)), stack.EXACT_TAIL)


@mapped
@functools.lru_cache(maxsize=64)
def _stacked_batch(model_name, structure, key, size, rows, n_stacks, threads, build_lock, contact: bool,
                   exact_tail: bool):
    if contact:  # exact_tail: read by ContactStackedBatch, a key of the cache
        return ContactStackedBatch(model_name, structure, key, size, rows, n_stacks, threads, build_lock)
    return StackedBatch(stacked_crossing_function(model_name, structure, key, size, rows), size, n_stacks, threads)
