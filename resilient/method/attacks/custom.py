"""User-defined attacks: the protocol a user's attack follows (:class:`LinkAttack`) and its schedule entry.

Part of the attack layer (:mod:`resilient.method.attacks` describes the model).
A user writes the attack as a subclass of :class:`LinkAttack`, a dataclass
holding its parameters, with up to three methods (each optional; the base's
do nothing)::

    init_state(batch_shape, n_robots, n_outputs, n_inputs) -> state
    measurements(k, y, stale, active, state, streams) -> (y, stale, state)
    commands(k, u, active, state) -> (u, state)

and schedules it with :class:`UserDefined` (``attack``, ``targets``,
``start_s``, ``end_s``). The class attribute :attr:`LinkAttack.kind` says which
type it counts as in the metrics (1 deception, 2 DoS). The kernels run batched:
``y (..., N, m)``, ``u (..., N, p)``, ``stale`` and ``active`` ``(..., N)``,
with ``...`` empty in a script and ``(B,)`` in a sweep; ``active`` marks the
robots whose window is open at step ``k``, and the layer keeps the kernels'
output only there (``np.where(active, new, old)``), so a kernel may compute on
every robot. docs/method.md ("User-defined attacks") has a complete example.

Rules that keep a run's numbers independent of the batch it runs in:

* The kernels are called at *every* step of every run whose plan holds the
  attack, whether or not a window is open: draw the same shapes every call.
* Draw only from ``streams`` (an :class:`AttackStreams`: this attack's own
  named streams, prefixed with :func:`stream_prefix`, so they never touch the
  method's ``"attack"``, ``"dos"``, ... streams).
* ``state`` is None, an array with the leading batch axis, or a tuple, list,
  dict or NamedTuple of such arrays (the simulation drops finished runs by
  indexing that axis).
* Change positions only in ``y[..., :2]``: a script's samples are poses
  ``(x, y, theta)`` (``m = 3``), the simulation's positions (``m = 2``); ``u``
  is the command as the link carries it (SI velocity in the simulation and on
  the single-integrator plant, ``[v, omega]`` on the robots).

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

import dataclasses
import zlib
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from ..constants import KIND_DECEPTION, KIND_DOS
from ..streams import Streams
from .entry import check_targets, check_window

__all__ = ["LinkAttack", "AttackStreams", "UserDefined", "check_link_attack", "same_attack", "stream_prefix"]


class LinkAttack:
    """Base class of a user-defined attack on the sensor/actuator link (the protocol; module docstring).

    Subclass it as a (frozen) dataclass: its fields are the attack's
    parameters, saved in every log's schedule; the sweep makes it with
    ``Name()`` (every field needs a default there).

    Attributes
    ----------
    kind : int
        Class attribute: the type the attack counts as in the metrics,
        :data:`resilient.method.constants.KIND_DECEPTION` (1, default) or
        :data:`~resilient.method.constants.KIND_DOS` (2).
    """

    kind: ClassVar[int] = KIND_DECEPTION

    def init_state(self, batch_shape: tuple[int, ...], n_robots: int, n_outputs: int, n_inputs: int) -> Any:
        """The attack's memory before the first step (None by default).

        Parameters
        ----------
        batch_shape : tuple of int
            ``()`` for one run, ``(B,)`` for a batch.
        n_robots : int
            N.
        n_outputs, n_inputs : int
            m (samples' width, >= 2) and p (commands' width).
        """
        return None

    def measurements(
        self, k: int, y: np.ndarray, stale: np.ndarray, active: np.ndarray, state: Any, streams: AttackStreams
    ) -> tuple[np.ndarray, np.ndarray, Any]:
        """Transform the samples of step ``k`` (identity by default).

        Parameters
        ----------
        k : int
            Control step (0 at the first).
        y : ndarray, shape (..., N, m)
            Samples about to be delivered (after the method's own attacks), m and rad (read-only).
        stale : ndarray of bool, shape (..., N)
            Which of them are stale (read-only). A sample marked stale also holds the
            step's command (the DoS link), unless :meth:`commands` says otherwise.
        active : ndarray of bool, shape (..., N)
            The robots with this attack's window open at ``k``.
        state : any
            From :meth:`init_state` or the previous call.
        streams : AttackStreams
            This attack's random streams.

        Returns
        -------
        y, stale, state
            The new samples (same shape), stale mask (bool, same shape) and state.
        """
        return y, stale, state

    def commands(self, k: int, u: np.ndarray, active: np.ndarray, state: Any) -> tuple[np.ndarray, Any]:
        """Transform the commands of step ``k`` (identity by default).

        Parameters
        ----------
        k : int
            Control step (the one of the last :meth:`measurements` call).
        u : ndarray, shape (..., N, p)
            Commands about to be delivered (read-only).
        active : ndarray of bool, shape (..., N)
        state : any

        Returns
        -------
        u, state
        """
        return u, state


def check_link_attack(name: str, value: Any) -> LinkAttack:
    """Return ``value`` if it follows the protocol (a :class:`LinkAttack` dataclass instance of kind 1 or 2).

    Raises
    ------
    TypeError, ValueError
        Naming ``name``, what was expected and what came.
    """
    if isinstance(value, type):
        raise TypeError(f"{name}: expected an instance of a LinkAttack subclass, got the class {value.__name__}")
    if not isinstance(value, LinkAttack):
        raise TypeError(
            f"{name}: expected an instance of a subclass of resilient.method.attacks.custom.LinkAttack, "
            f"got {type(value).__name__}"
        )
    if not dataclasses.is_dataclass(value):
        raise TypeError(
            f"{name}: expected a LinkAttack written as a dataclass (its fields are saved in logs), "
            f"got {type(value).__name__}, which is not one"
        )
    kind = getattr(value, "kind", None)
    if isinstance(kind, bool) or kind not in (KIND_DECEPTION, KIND_DOS):
        raise ValueError(f"{name}: expected {type(value).__name__}.kind to be 1 (deception) or 2 (DoS), got {kind!r}")
    for method in ("init_state", "measurements", "commands"):
        if not callable(getattr(value, method, None)):
            raise TypeError(f"{name}: {type(value).__name__}.{method} is not callable")
    return value


def same_attack(a: LinkAttack, b: LinkAttack) -> bool:
    """Whether two attacks are one: the same class and ``repr`` (parameters), as :func:`stream_prefix` tells them.

    Not ``==``: a dataclass holding an array would compare elementwise.
    """
    return a is b or (type(a) is type(b) and repr(a) == repr(b))


def stream_prefix(attack: LinkAttack) -> str:
    """Prefix of an attack's stream names: ``"user."`` and a CRC-32 of its ``repr`` (class and parameters).

    Equal attacks share their streams and different ones never do, in a script,
    a batch or a sweep worker alike.
    """
    return f"user.{zlib.crc32(repr(attack).encode('utf-8')):08x}"


class AttackStreams:
    """One attack's view of a run's :class:`~resilient.method.streams.Streams`: names prefixed, nothing else.

    Parameters
    ----------
    streams : Streams
    prefix : str
        :func:`stream_prefix` of the attack.
    """

    def __init__(self, streams: Streams, prefix: str):
        self._streams = streams
        self.prefix = prefix

    @property
    def batch(self) -> int | None:
        """Runs of the batch, None for one run (draws then have no leading axis)."""
        return self._streams.batch

    def uniform(self, name: str, shape: Sequence[int] | int) -> np.ndarray:
        """Uniform draws in [0, 1) of ``shape`` (plus the batch axis) from this attack's stream ``name``."""
        return self._streams.uniform(f"{self.prefix}.{name}", shape)

    def normal(self, name: str, shape: Sequence[int] | int) -> np.ndarray:
        """Standard normal draws of ``shape`` (plus the batch axis) from this attack's stream ``name``."""
        return self._streams.normal(f"{self.prefix}.{name}", shape)


@dataclasses.dataclass(frozen=True)
class UserDefined:
    """A user-defined attack on some robots over a window: the schedule entry of a :class:`LinkAttack`.

    Parameters
    ----------
    attack : LinkAttack
        The attack (an instance); its ``kind`` is the type the window counts as.
    targets : sequence of int
        0-based robot indices.
    start_s : float
        Onset (s after the first control step).
    end_s : float or None
        End (s, exclusive); ``None`` lasts to the end of the run.
    """

    attack: LinkAttack
    targets: tuple[int, ...]
    start_s: float
    end_s: float | None = None

    def __post_init__(self) -> None:
        check_link_attack("attack", self.attack)
        object.__setattr__(self, "targets", check_targets(self.targets))
        start, end = check_window(self.start_s, self.end_s)
        object.__setattr__(self, "start_s", start)
        object.__setattr__(self, "end_s", end)

    @property
    def kind(self) -> int:
        """The type the window counts as (the attack's ``kind``)."""
        return int(self.attack.kind)
