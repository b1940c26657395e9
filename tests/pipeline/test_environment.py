"""The build's pinned environment: environment.yml agrees with requirements.lock, and the lock covers pyproject."""

from __future__ import annotations

import re
import tomllib
from importlib import metadata

from conftest import ROOT


def _lock() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "requirements.lock").read_text().splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            name, _, version = line.partition("==")
            assert version, f"requirements.lock: '{line}' is not pinned with =="
            pins[name.lower().replace("_", "-")] = version
    return pins


def _environment_pins() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "environment.yml").read_text().splitlines():
        match = re.match(r"^\s*-\s*([A-Za-z0-9_.-]+)==?([^=\s#]+)\s*(#.*)?$", line)  # conda's = and pip's ==
        if match and match.group(1) != "python":
            pins[match.group(1).lower()] = match.group(2)
    return pins


def test_environment_yml_agrees_with_the_lock():
    lock, env = _lock(), _environment_pins()
    assert len(env) >= 10
    for name, version in env.items():
        assert name in lock, f"environment.yml pins {name}, which requirements.lock does not have"
        assert lock[name] == version, f"environment.yml pins {name}={version} but requirements.lock has {lock[name]}"


def test_every_dependency_is_pinned_in_the_lock_and_the_environment():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    wanted = list(project["dependencies"]) + list(project["optional-dependencies"]["test"])
    lock, env = _lock(), _environment_pins()
    for requirement in wanted:
        name = re.split(r"[<>=!~ \[]", requirement)[0].lower()
        assert name in lock, f"{name} is a dependency but is not pinned in requirements.lock"
        assert name in env, f"{name} is a dependency but environment.yml does not list it"


def test_the_running_environment_is_the_locked_one():
    lock = _lock()
    for name in ("numpy", "scipy", "pandas", "matplotlib", "allantools", "papermill", "nbconvert"):
        assert metadata.version(name) == lock[name], (f"{name} {metadata.version(name)} installed, "
                                                      f"lock says {lock[name]}; run make setup")
