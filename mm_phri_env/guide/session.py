"""A within-subject session: its conditions, their counterbalanced order, trials and questionnaire.

A session file (TOML) lists the conditions as resolvers × tasks × admittance regimes (a regime
is a named set of env keyword arguments, as a study's regimes are), how many practice trials
come before each condition's measured ones, the rest between conditions and the questionnaire
after each condition (the raw NASA-TLX: six subscales from 0 to 100 in steps of 5, Hart and
Staveland 1988; the raw score is their mean, Hart 2006)::

    env = "mm_phri_env/PlanarMM-v0"
    resolvers = ["mpp", "pg-exp1"]
    tasks = ["paper-rectangle"]
    practice = 1
    trials = 1
    rest_seconds = 30
    [[regimes]]
    name = "C120 M20"
    env_kwargs = {admittance = {mass = [20.0, 20.0, 1.176], damping = [120.0, 120.0, 17.0]}}

The order of the conditions is a row of a balanced Latin square (Williams 1949): each condition
comes first, and follows each other condition, equally often across a multiple of n participants
(2n where the number of conditions n is odd). Participant ``P07`` takes row 6 (its number − 1,
modulo the rows). A participant is stored by an id (letters then digits), never by a name.
"""

from __future__ import annotations

import itertools
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mm_phri_env._validation import check_int, check_path
from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidTypeError,
    MMPhriError,
    UnknownNameError,
    check_finite_number,
)
from mm_phri_env.guide.spring import VirtualSpring

#: The keys of a session file.
SESSION_KEYS = ("env", "resolvers", "tasks", "regimes", "env_kwargs", "practice", "trials",
                "rest_seconds", "seed", "questionnaire", "spring")
#: The questionnaires a session can ask after each condition.
QUESTIONNAIRES = ("nasa-tlx", "none")
#: The raw NASA-TLX's subscales, in the order it asks them.
TLX_SCALES = ("mental", "physical", "temporal", "performance", "effort", "frustration")
#: A participant id: one to four letters, then one to six digits (``P07``, ``S012``).
PARTICIPANT_ID = re.compile(r"[A-Za-z]{1,4}[0-9]{1,6}")
#: Seeds of a condition's practice trials start this far after the measured ones' (so practice
#: does not rehearse the measured episode of a random task).
PRACTICE_SEED_OFFSET = 1000


class SessionError(MMPhriError, ValueError):
    """A session file or a participant's answer that cannot be used (the message says why)."""


def balanced_latin_square(n: int) -> list[list[int]]:
    """The rows of a balanced Latin square of ``n`` conditions (Williams 1949).

    Row 0 is 0, 1, n−1, 2, n−2, …; row r adds r modulo n. For odd n the reversed rows follow, so
    every condition follows every other equally often over all the rows (n rows, or 2n).
    """
    check_int("n", n, 1)
    first, lo, hi = [0], 1, n - 1
    while len(first) < n:
        first.append(lo)
        lo += 1
        if len(first) < n:
            first.append(hi)
            hi -= 1
    rows = [[(c + r) % n for c in first] for r in range(n)]
    if n % 2 == 1 and n > 1:
        rows += [row[::-1] for row in rows]
    return rows


def participant_number(pid: Any) -> int:
    """The number in a participant id (``P07`` → 7).

    Raises:
        SessionError: on an id that is not letters then digits (a name is refused).
    """
    if not isinstance(pid, str) or PARTICIPANT_ID.fullmatch(pid) is None:
        raise SessionError(
            f"participant id must be one to four letters then digits (e.g. 'P07'), never a name; "
            f"got {pid!r:.40}")
    return int(re.sub(r"^[A-Za-z]+", "", pid))


def tlx_scores(answer: Any) -> dict[str, int]:
    """A raw NASA-TLX answer checked: each of :data:`TLX_SCALES`, 0 to 100 in steps of 5.

    Raises:
        SessionError: on a missing or extra subscale, or a score off the scale.
    """
    if not isinstance(answer, dict) or set(answer) != set(TLX_SCALES):
        got = sorted(answer) if isinstance(answer, dict) else answer
        raise SessionError(f"a NASA-TLX answer has the subscales {', '.join(TLX_SCALES)}; got {got!r:.120}")
    out = {}
    for name in TLX_SCALES:
        v = answer[name]
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 100 or v % 5:
            raise SessionError(f"NASA-TLX {name} must be 0 to 100 in steps of 5, got {v!r:.20}")
        out[name] = int(v)
    return out


@dataclass(frozen=True)
class Condition:
    """One condition: a resolver on a task under a regime (its env keyword arguments)."""

    index: int
    resolver: str
    task: str
    regime: str
    env_kwargs: dict[str, Any]

    @property
    def name(self) -> str:
        """``resolver / task / regime`` (the regime left out when the session has none)."""
        parts = [self.resolver, self.task] + ([self.regime] if self.regime else [])
        return " / ".join(parts)


@dataclass(frozen=True)
class Trial:
    """One episode of a session: its condition, whether it is practice, its number and seed."""

    condition: Condition
    practice: bool
    number: int
    seed: int


@dataclass(frozen=True)
class Session:
    """A session file, checked (see the module docstring); :meth:`from_toml` reads one."""

    env: str = "mm_phri_env/PlanarMM-v0"
    resolvers: tuple[str, ...] = ("mpp", "pg-exp1")
    tasks: tuple[str, ...] = ("paper-rectangle",)
    regimes: tuple[dict[str, Any], ...] = ()
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    practice: int = 1
    trials: int = 1
    rest_seconds: float = 30.0
    seed: int = 0
    questionnaire: str = "nasa-tlx"
    spring: VirtualSpring = field(default_factory=VirtualSpring)

    @classmethod
    def from_toml(cls, path: Any) -> Session:
        """Read and check a session file.

        Raises:
            SessionError: on a file that is not TOML, an unknown key (the message lists the valid
                ones) or a bad value (named).
        """
        p = check_path("session file", path)
        try:
            data = tomllib.loads(Path(p).read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError) as err:
            raise SessionError(f"session file {str(p)!r}: {err}") from err
        return cls.from_mapping(data, source=str(p))

    @classmethod
    def from_mapping(cls, data: Any, source: str = "session") -> Session:
        """A session from a mapping of :data:`SESSION_KEYS` (checked as :meth:`from_toml`)."""
        if not isinstance(data, dict):
            raise SessionError(f"{source}: a session is a table of keys, got {data!r:.80}")
        unknown = sorted(set(data) - set(SESSION_KEYS))
        if unknown:
            raise SessionError(str(UnknownNameError(f"{source} key", unknown[0], SESSION_KEYS)))
        kw = dict(data)
        for key in ("resolvers", "tasks", "regimes"):
            if key in kw:
                if not isinstance(kw[key], list | tuple):
                    raise SessionError(f"{source}: {key} must be a list, got {kw[key]!r:.80}")
                kw[key] = tuple(kw[key])
        if "spring" in kw:
            spring = kw["spring"]
            if not isinstance(spring, dict) or set(spring) - {"stiffness", "damping", "max_force"}:
                raise SessionError(f"{source}: spring is a table of stiffness (N/m), damping "
                                   f"(N·s/m) and max_force (N), got {spring!r:.80}")
            try:
                kw["spring"] = VirtualSpring(**spring)
            except (InvalidParameterError, InvalidTypeError) as err:
                raise SessionError(f"{source}: spring: {err}") from err
        try:
            return cls(**kw)
        except SessionError as err:
            raise SessionError(f"{source}: {err}") from err

    def __post_init__(self) -> None:
        try:
            self._check()
        except (InvalidParameterError, InvalidTypeError, UnknownNameError) as err:
            raise SessionError(str(err)) from err

    def _check(self) -> None:
        if not isinstance(self.env, str):
            raise SessionError(f"env must be an environment id, got {self.env!r:.80}")
        for key in ("resolvers", "tasks"):
            names = getattr(self, key)
            if not names or not all(isinstance(n, str) and n for n in names):
                raise SessionError(f"{key} must be a non-empty list of names, got {names!r:.80}")
            if len(set(names)) != len(names):
                raise SessionError(f"{key} lists a name twice: {list(names)!r}")
        if not isinstance(self.env_kwargs, dict):
            raise SessionError(f"env_kwargs must be a table, got {self.env_kwargs!r:.80}")
        seen = set()
        for reg in self.regimes:
            if (not isinstance(reg, dict) or not isinstance(reg.get("name"), str) or not reg["name"]
                    or set(reg) - {"name", "env_kwargs"}
                    or not isinstance(reg.get("env_kwargs", {}), dict)):
                raise SessionError(
                    f"a regime is {{name = \"...\", env_kwargs = {{...}}}}, got {reg!r:.80}")
            if reg["name"] in seen:
                raise SessionError(f"regime {reg['name']!r} is listed twice")
            seen.add(reg["name"])
        check_int("practice", self.practice, 0, 20)
        check_int("trials", self.trials, 1, 20)
        check_int("seed", self.seed, 0)
        rest = check_finite_number("rest_seconds", self.rest_seconds)
        if rest < 0:
            raise SessionError(f"rest_seconds must be >= 0, got {rest!r}")
        if self.questionnaire not in QUESTIONNAIRES:
            raise SessionError(str(UnknownNameError("questionnaire", self.questionnaire, QUESTIONNAIRES)))
        if not isinstance(self.spring, VirtualSpring):
            raise SessionError(f"spring must be a VirtualSpring, got {self.spring!r:.80}")

    @property
    def conditions(self) -> list[Condition]:
        """The conditions: resolvers × tasks × regimes, numbered in that order."""
        regimes = self.regimes or ({"name": "", "env_kwargs": {}},)
        out = []
        for i, (res, task, reg) in enumerate(itertools.product(self.resolvers, self.tasks, regimes)):
            out.append(Condition(i, res, task, reg["name"],
                                 {**self.env_kwargs, **reg.get("env_kwargs", {})}))
        return out

    def order(self, participant: str) -> list[Condition]:
        """The conditions in ``participant``'s order (its row of :func:`balanced_latin_square`)."""
        conds = self.conditions
        rows = balanced_latin_square(len(conds))
        row = rows[(participant_number(participant) - 1) % len(rows)]
        return [conds[i] for i in row]

    def trial_plan(self, participant: str) -> list[Trial]:
        """Every trial of ``participant``'s session, in order: each condition's practice, then its trials."""
        out = []
        for cond in self.order(participant):
            for p in range(self.practice):
                out.append(Trial(cond, True, p, self.seed + PRACTICE_SEED_OFFSET + p))
            for j in range(self.trials):
                out.append(Trial(cond, False, j, self.seed + j))
        return out

    def make_env(self, condition: Condition, **extra: Any) -> Any:
        """The env of ``condition`` (Gymnasium's ``make`` with its resolver, task and regime).

        Raises:
            SessionError: where the env refuses the condition (its error named).
        """
        import gymnasium as gym

        import mm_phri_env  # noqa: F401  (registers the envs)

        try:
            return gym.make(self.env, resolver=condition.resolver, task=condition.task,
                            **condition.env_kwargs, **extra)
        except (MMPhriError, TypeError, gym.error.Error) as err:
            raise SessionError(f"condition {condition.name!r}: {err}") from err

    def check_envs(self) -> None:
        """Build every condition's env once, so a bad name fails before the participant starts."""
        for cond in self.conditions:
            self.make_env(cond).close()

    def to_dict(self) -> dict[str, Any]:
        """The session as the file's keys (for the dataset's metadata)."""
        return {"env": self.env, "resolvers": list(self.resolvers), "tasks": list(self.tasks),
                "regimes": [dict(r) for r in self.regimes], "env_kwargs": dict(self.env_kwargs),
                "practice": self.practice, "trials": self.trials, "rest_seconds": self.rest_seconds,
                "seed": self.seed, "questionnaire": self.questionnaire,
                "spring": {"stiffness": self.spring.stiffness, "damping": self.spring.damping,
                           "max_force": self.spring.max_force}}
