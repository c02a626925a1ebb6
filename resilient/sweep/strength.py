"""The attack-strength axis of a sweep: levels, their text tokens, and which attacks they change.

Part of :mod:`resilient.sweep`. A strength level is written as a token:

``default``
    The paper's attack: DoS stale probability ``mu = 0.5``
    (:class:`resilient.method.attacks.schedule.DoS`), deception bias magnitude uniform in
    0.3-0.6 m (:class:`resilient.method.attacks.schedule.Deception`). Run keys and seeds of
    the default level are those of a sweep without the strength axis.
``mu<p>``
    DoS stale probability ``p`` in (0, 1], e.g. ``mu0.95``; ``mu1.0`` jams the
    link from the onset on (every sample and every command stale).
``mag<low>-<high>``
    Deception bias magnitude uniform in ``[low, high]`` m, e.g. ``mag0.8-1.2``.
``mu<p>+mag<low>-<high>``
    Both (a hybrid attack strengthened in both of its kinds).
``d<steps>``
    The delay attack's ``d``, fixed, in control steps (1 to
    ``attacks.link.MAX_DELAY_STEPS``), e.g. ``d20``; the default level draws
    ``d`` per robot from ``scenarios.RANDOM_DELAY_STEPS``.

A level changes the attacks it names a parameter of: ``mu`` the DoS and
hybrid attacks, ``mag`` the deception, hybrid and coordinated ones (a hybrid
robot draws deception or DoS, and each uses its kind's parameter; the
coordinated liars share one vector of that magnitude), ``d`` the delay
attack. The grid pairs an attack only with the levels that change it (and
``default``), so a DoS level never duplicates the default deception cells.
The replay, stealthy and user-defined attacks have no parameter here: they
run the ``default`` level only.
"""

from __future__ import annotations

import dataclasses
import re

__all__ = ["DEFAULT_STRENGTH", "Strength", "parse_strength", "canonical_strength", "applies"]

#: Token of the paper's attack strength (the level of a sweep without a strength axis).
DEFAULT_STRENGTH = "default"

_MU_RE = re.compile(r"^mu([0-9.eE+-]+)$")
_D_RE = re.compile(r"^d([0-9]+)$")
_MAG_RE = re.compile(r"^mag([0-9.eE]+)-([0-9.eE]+)$")


@dataclasses.dataclass(frozen=True)
class Strength:
    """One attack-strength level.

    Attributes
    ----------
    mu : float or None
        DoS stale probability in (0, 1]; ``None``: the default (0.5).
    magnitude : (float, float) or None
        Deception bias magnitude bounds (m); ``None``: the default (0.3, 0.6).
    delay_steps : int or None
        The delay attack's fixed ``d`` (control steps); ``None``: the default range.
    """

    mu: float | None = None
    magnitude: tuple[float, float] | None = None
    delay_steps: int | None = None

    @property
    def token(self) -> str:
        """Canonical token (``"default"``, ``"mu0.8"``, ``"mag0.8-1.2"``, ``"mu0.8+mag0.8-1.2"``, ``"d20"``)."""
        if self.delay_steps is not None:
            return f"d{self.delay_steps}"
        parts = []
        if self.mu is not None:
            parts.append(f"mu{self.mu!r}")
        if self.magnitude is not None:
            parts.append(f"mag{self.magnitude[0]!r}-{self.magnitude[1]!r}")
        return "+".join(parts) if parts else DEFAULT_STRENGTH


def _number(name: str, text: str, token: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{name}: expected a number in the strength {token!r}, got {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise ValueError(f"{name}: expected a finite number in the strength {token!r}, got {text!r}")
    return value


def parse_strength(token: str, name: str = "strengths") -> Strength:
    """Parse a strength token (module docstring); raise ValueError naming ``name`` if it is not one."""
    if not isinstance(token, str):
        raise TypeError(f"{name}: expected a strength token such as 'mu0.8' or 'mag0.8-1.2', got {token!r}")
    if token == DEFAULT_STRENGTH:
        return Strength()
    m_d = _D_RE.match(token)
    if m_d:
        from resilient.method.attacks.link import MAX_DELAY_STEPS

        steps = int(m_d.group(1))
        if not 1 <= steps <= MAX_DELAY_STEPS:
            raise ValueError(f"{name}: expected the delay of {token!r} in 1..{MAX_DELAY_STEPS} steps, got {steps}")
        return Strength(delay_steps=steps)
    mu: float | None = None
    magnitude: tuple[float, float] | None = None
    for part in token.split("+"):
        m_mu, m_mag = _MU_RE.match(part), _MAG_RE.match(part)
        if m_mu and mu is None:
            mu = _number(name, m_mu.group(1), token)
            if not 0.0 < mu <= 1.0:
                raise ValueError(f"{name}: expected the DoS stale probability of {token!r} in (0, 1], got {mu}")
        elif m_mag and magnitude is None:
            low, high = _number(name, m_mag.group(1), token), _number(name, m_mag.group(2), token)
            if not 0.0 <= low <= high <= 10.0:
                raise ValueError(
                    f"{name}: expected the deception magnitudes of {token!r} as 0 <= low <= high <= 10 m, "
                    f"got {low}-{high}"
                )
            magnitude = (low, high)
        else:
            raise ValueError(
                f"{name}: expected 'default', 'mu<p>', 'mag<low>-<high>', 'mu<p>+mag<low>-<high>' or 'd<steps>', "
                f"got {token!r}"
            )
    return Strength(mu, magnitude)


def canonical_strength(token: str, name: str = "strengths") -> str:
    """Return the canonical form of a strength token (``"mu1"`` -> ``"mu1.0"``)."""
    return parse_strength(token, name).token


def applies(token: str, attack: str) -> bool:
    """Whether the level ``token`` changes ``attack`` (``default`` pairs with every attack)."""
    s = parse_strength(token)
    if s.delay_steps is not None:
        return attack == "delay"
    if s.mu is None and s.magnitude is None:
        return True
    if attack == "hybrid":
        return True
    if attack == "dos":
        return s.mu is not None
    if attack in ("deception", "coordinated"):
        return s.magnitude is not None
    return False
