"""The package's one error base: every exception type of connector_envs derives from
:class:`ConnectorEnvsError` and from the builtin it always derived from, so ``except ConnectorEnvsError``
catches the package's own errors and an existing ``except ValueError`` (or ``KeyError``, ...) still
catches each of them."""

from __future__ import annotations

__all__ = ["ConnectorEnvsError"]


class ConnectorEnvsError(Exception):
    """Base of the package's own exception types (the command line reports them as ``error: ...``)."""
