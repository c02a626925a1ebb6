"""Named random streams, identical for one run and for a batch of runs.

Every stochastic piece of the method draws from a *named* stream
(``"measurement"``, ``"dos"``, ``"doa"``, ...). Each name is an independent
child of the run's generator, derived from its seed sequence by a stable hash
of the name, so

* a run gives the same numbers whether it is simulated alone (an experiment
  script, shape ``(N, 2)``) or inside a batch of thousands (shape
  ``(B, N, 2)``), whatever the batch size or the order in which names are
  first used;
* adding a new stochastic piece (a new name) never changes the numbers of the
  existing ones.

A name is bound to one kind of draw and one shape per call (its first use);
draws are served from per-run blocks of ``block`` calls, which is transparent
for these kinds (a block of K draws of shape ``s`` equals K draws of ``s``).

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence

import numpy as np

from .validation import check_generator, check_int

__all__ = ["Streams", "child_generator"]


def _seed_sequence(rng: np.random.Generator) -> np.random.SeedSequence:
    ss = getattr(rng.bit_generator, "seed_seq", None) or getattr(rng.bit_generator, "_seed_seq", None)
    if not isinstance(ss, np.random.SeedSequence):
        raise TypeError("rng: its bit generator has no SeedSequence; make it with np.random.default_rng(seed)")
    return ss


def child_generator(ss: np.random.SeedSequence, name: str) -> np.random.Generator:
    """Return the generator of stream ``name`` under seed sequence ``ss`` (stable across versions)."""
    key = zlib.crc32(name.encode("utf-8"))
    child = np.random.SeedSequence(entropy=ss.entropy, spawn_key=tuple(ss.spawn_key) + (key,), pool_size=ss.pool_size)
    return np.random.Generator(np.random.PCG64(child))


class Streams:
    """Random streams for one run (``rngs`` a Generator) or a batch (a sequence of Generators).

    Parameters
    ----------
    rngs : numpy.random.Generator or sequence of Generator
        One generator per run. Each is *spawned once* (``Generator.spawn``),
        so two ``Streams`` made from the same generator differ, and the
        generator's own stream of numbers is left untouched.
    block : int
        Draws served per refill of each run's buffer (memory against Python
        overhead; does not change the numbers).

    Attributes
    ----------
    batch : int or None
        Number of runs, or ``None`` for a single run (draws then have no
        leading batch axis).
    """

    def __init__(self, rngs: np.random.Generator | Sequence[np.random.Generator], *, block: int = 16):
        if isinstance(rngs, np.random.Generator):
            gens = [rngs]
            self.batch: int | None = None
        elif isinstance(rngs, (list, tuple)) or (isinstance(rngs, np.ndarray) and rngs.dtype == object):
            gens = list(rngs)
            if not gens:
                raise ValueError("rngs: expected at least one Generator, got an empty sequence")
            self.batch = len(gens)
        else:
            raise TypeError(
                f"rngs: expected a numpy.random.Generator or a sequence of them, got {type(rngs).__name__}"
            )
        for i, g in enumerate(gens):
            check_generator(f"rngs[{i}]" if self.batch is not None else "rngs", g)
        self.block = check_int("block", block, low=1)
        self._seeds = [_seed_sequence(g.spawn(1)[0]) for g in gens]
        self._gens: dict[str, list[np.random.Generator]] = {}
        self._bound: dict[str, tuple[str, tuple[int, ...]]] = {}
        self._buffers: dict[str, np.ndarray] = {}
        self._cursor: dict[str, int] = {}

    @classmethod
    def _from_parts(cls, batch, block, seeds, gens, bound, buffers, cursor) -> Streams:
        new = cls.__new__(cls)
        new.batch, new.block, new._seeds = batch, block, seeds
        new._gens, new._bound, new._buffers, new._cursor = gens, bound, buffers, cursor
        return new

    @property
    def names(self) -> tuple[str, ...]:
        """The streams drawn from so far, sorted: what a run's randomness has touched."""
        return tuple(sorted(self._bound))

    def take(self, index: Sequence[int] | np.ndarray) -> Streams:
        """Return the streams of a subset of the runs of a batch, continuing where they are."""
        if self.batch is None:
            raise ValueError("take: a single-run Streams has no batch to index")
        idx = np.asarray(index, dtype=np.intp).ravel()
        if idx.size and (idx.min() < 0 or idx.max() >= self.batch):
            raise ValueError(f"index: expected run indices in [0, {self.batch}), got {idx.min()}..{idx.max()}")
        return Streams._from_parts(
            int(idx.size),
            self.block,
            [self._seeds[i] for i in idx],
            {k: [v[i] for i in idx] for k, v in self._gens.items()},
            dict(self._bound),
            {k: v[idx].copy() for k, v in self._buffers.items()},
            dict(self._cursor),
        )

    def _draw(self, name: str, kind: str, shape: tuple[int, ...]) -> np.ndarray:
        bound = self._bound.get(name)
        if bound is None:
            self._bound[name] = (kind, shape)
            self._gens[name] = [child_generator(ss, name) for ss in self._seeds]
            self._cursor[name] = self.block
        elif bound != (kind, shape):
            raise ValueError(
                f"name: stream {name!r} is bound to {bound[0]} draws of shape {bound[1]}, "
                f"got a request for {kind} draws of shape {shape}"
            )
        if self._cursor[name] >= self.block:
            gens = self._gens[name]
            # A fresh buffer filled in place: no per-run temporaries to stack, and
            # views handed out before the refill stay valid.
            buf = np.empty((len(gens), self.block, *shape))
            if kind == "normal":
                for g, row in zip(gens, buf, strict=False):
                    g.standard_normal(out=row)
            else:
                for g, row in zip(gens, buf, strict=False):
                    g.random(out=row)
            self._buffers[name] = buf
            self._cursor[name] = 0
        out = self._buffers[name][:, self._cursor[name]]
        self._cursor[name] += 1
        return out[0] if self.batch is None else out

    def normal(self, name: str, shape: Sequence[int] | int) -> np.ndarray:
        """Standard normal draws of ``shape`` (with a leading batch axis for a batch)."""
        return self._draw(name, "normal", _shape(shape))

    def uniform(self, name: str, shape: Sequence[int] | int) -> np.ndarray:
        """Uniform draws in [0, 1) of ``shape`` (with a leading batch axis for a batch)."""
        return self._draw(name, "uniform", _shape(shape))


def _shape(shape: Sequence[int] | int) -> tuple[int, ...]:
    if isinstance(shape, (int, np.integer)):
        shape = (int(shape),)
    out = tuple(int(s) for s in shape)
    if any(s < 0 for s in out):
        raise ValueError(f"shape: expected non-negative sizes, got {out}")
    return out
