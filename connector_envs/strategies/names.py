"""Strategy names, parsed in one place: a scripted strategy (``grid``, ...), a saved policy
(``policy:PATH/model.zip`` or ``policy:NAME``, a shipped one) or a class a user brings
(``py:package.module:Class``). :func:`parse_strategy_name` reads a name into a :class:`StrategyName`;
``str()`` of one is its leaderboard name again (what every record carries)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..errors import ConnectorEnvsError
from .search import STRATEGIES

__all__ = [
    "POLICY_PREFIX",
    "PY_PREFIX",
    "VALID_NAMES",
    "StrategyName",
    "UnknownStrategyError",
    "is_strategy_name",
    "parse_strategy_name",
    "policy_name",
]

POLICY_PREFIX = "policy:"
PY_PREFIX = "py:"
#: The strategy names a leaderboard takes, as error messages list them.
VALID_NAMES = f"{', '.join(STRATEGIES)}, policy:PATH/model.zip, policy:NAME (shipped) or py:module:Class"

Kind = Literal["builtin", "policy", "py"]


class UnknownStrategyError(ConnectorEnvsError, KeyError):
    """A strategy name of none of the valid forms; the message lists them."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


@dataclass(frozen=True)
class StrategyName:
    """A parsed strategy name.

    Attributes:
        kind: ``"builtin"`` (a scripted strategy of :data:`~connector_envs.strategies.STRATEGIES`),
            ``"policy"`` (a saved model) or ``"py"`` (a user's class).
        target: The scripted strategy's name, the policy's reference (a path or a shipped policy's name),
            or ``module:Class``.
    """

    kind: Kind
    target: str

    @property
    def module(self) -> str:
        """A ``py`` strategy's module."""
        return self.target.partition(":")[0]

    @property
    def cls(self) -> str:
        """A ``py`` strategy's class name."""
        return self.target.partition(":")[2]

    def __str__(self) -> str:
        prefix = {"builtin": "", "policy": POLICY_PREFIX, "py": PY_PREFIX}[self.kind]
        return prefix + self.target


def parse_strategy_name(name: str) -> StrategyName:
    """The :class:`StrategyName` a leaderboard name means (a policy's reference is not resolved here).

    Raises:
        UnknownStrategyError: none of the valid forms (the message lists them); a ``KeyError``.
    """
    if name in STRATEGIES:
        return StrategyName("builtin", name)
    if name.startswith(POLICY_PREFIX):
        return StrategyName("policy", name.removeprefix(POLICY_PREFIX))
    module, sep, cls = name.removeprefix(PY_PREFIX).partition(":")
    if name.startswith(PY_PREFIX) and sep and module and cls and ":" not in cls:
        return StrategyName("py", f"{module}:{cls}")
    raise UnknownStrategyError(f"unknown strategy {name!r}; valid: {VALID_NAMES}")


def is_strategy_name(name: str) -> bool:
    """Whether ``name`` is a scripted strategy's name, ``policy:PATH`` or ``py:module:Class``."""
    try:
        parse_strategy_name(name)
    except UnknownStrategyError:
        return False
    return True


def policy_name(reference: object) -> str:
    """The leaderboard name of the saved policy ``reference`` (a path or a shipped policy's name)."""
    return str(StrategyName("policy", str(reference)))
