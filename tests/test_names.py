"""Strategy names are parsed in one place (connector_envs.strategies.names), task names checked in one
(connector_envs.registry), and every error of the package derives from ConnectorEnvsError while staying
the builtin it was."""

from __future__ import annotations

import pytest

from connector_envs.errors import ConnectorEnvsError
from connector_envs.graph import GraphError
from connector_envs.registry import TASKS, UnknownTaskError, check_tasks, task_name
from connector_envs.rl.train import ConfigError
from connector_envs.strategies import STRATEGIES
from connector_envs.strategies.isolated import StrategyError
from connector_envs.strategies.names import (
    StrategyName,
    UnknownStrategyError,
    is_strategy_name,
    parse_strategy_name,
    policy_name,
)


@pytest.mark.parametrize(
    ("name", "kind", "target"),
    [
        ("grid", "builtin", "grid"),
        ("policy:runs/a/model.zip", "policy", "runs/a/model.zip"),
        ("policy:plane-op9", "policy", "plane-op9"),
        ("py:pkg.mod:Cls", "py", "pkg.mod:Cls"),
    ],
)
def test_a_name_parses_into_its_kind_and_back(name, kind, target):
    parsed = parse_strategy_name(name)
    assert parsed == StrategyName(kind, target) and str(parsed) == name and is_strategy_name(name)


def test_a_py_name_names_its_module_and_class():
    parsed = parse_strategy_name("py:pkg.mod:Cls")
    assert (parsed.module, parsed.cls) == ("pkg.mod", "Cls")
    assert policy_name("runs/a/model.zip") == "policy:runs/a/model.zip"


@pytest.mark.parametrize("name", ["gird", "py:mod", "py::Cls", "py:mod:", "py:a:b:c", ""])
def test_a_bad_name_is_refused_listing_every_valid_form(name):
    with pytest.raises(UnknownStrategyError) as err:
        parse_strategy_name(name)
    assert isinstance(err.value, KeyError) and isinstance(err.value, ConnectorEnvsError)
    assert all(s in str(err.value) for s in STRATEGIES) and "py:module:Class" in str(err.value)
    assert not is_strategy_name(name)


def test_a_task_name_is_checked_in_one_place():
    assert task_name("Connector/Plane-v0") == "plane" and task_name("chair", env_ids=False) == "chair"
    with pytest.raises(UnknownTaskError) as err:
        task_name("table")
    # a KeyError and a ValueError, as the checks it replaces raised; the message lists the valid names
    assert isinstance(err.value, KeyError) and isinstance(err.value, ValueError)
    assert all(t in str(err.value) for t in TASKS) and "Gymnasium ids" in str(err.value)
    with pytest.raises(UnknownTaskError, match="unknown tasks \\['table'\\]"):
        check_tasks(["plane", "table"])
    check_tasks(TASKS)  # positive control


@pytest.mark.parametrize(
    ("error", "builtin"),
    [(GraphError, ValueError), (ConfigError, ValueError), (StrategyError, RuntimeError)],
)
def test_the_packages_errors_share_one_base_and_keep_their_builtin(error, builtin):
    assert issubclass(error, ConnectorEnvsError) and issubclass(error, builtin)
