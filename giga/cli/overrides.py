"""The command line's overrides checked before Hydra runs anything: one sentence and exit status 2.

Hydra reports a group option that does not exist, or a key no setting has, with exit status 1 and
no suggestion. Composing the config once beforehand, with the same overrides, finds the same
mistakes; each is then named with its closest valid spellings, as every other bad input is.
"""

from __future__ import annotations

import difflib
import re

SUGGESTIONS = 3
OTHER_CONFIG = ("-cn", "--config-name", "-cp", "--config-path", "-cd", "--config-dir")  # not giga's config
SKIPPED = ("-m", "--multirun", *OTHER_CONFIG)


def override_problem(args: list[str]) -> str | None:
    """Why giga's config cannot take the overrides in ``args``, or None (also for sweeps, ``-m`` or
    ``key=a,b``, which Hydra expands job by job, and for another config than giga's)."""
    from hydra.errors import ConfigCompositionException, MissingConfigException, OverrideParseException

    if any(a.partition("=")[0] in SKIPPED for a in args):
        return None
    overrides = [a for a in args if "=" in a and not a.startswith("-") and not override_key(a).startswith("hydra.")]
    try:
        if _sweeps(overrides):  # a sweep an experiment makes a multirun (hydra.mode): Hydra expands it job by job
            return None
        compose(overrides)
    except MissingConfigException as exc:
        return _missing_option(str(exc))
    except ConfigCompositionException as exc:
        return _wrong_value(exc) or _unknown_key(str(exc), overrides)
    except OverrideParseException as exc:
        return f"cannot read the overrides ({str(exc).splitlines()[0]}): write them as key=value"
    return None


def _sweeps(overrides: list[str]) -> bool:
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return any(o.is_sweep_override() for o in OverridesParser.create().parse_overrides(overrides))


def compose(overrides: list[str]):
    """giga's config as ``giga <overrides>`` composes it (Hydra's global state left clear)."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from giga.plugins.search_path import register_search_path

    register_search_path()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module("giga.conf", version_base="1.3"):
            return compose("giga", overrides=overrides)
    finally:
        GlobalHydra.instance().clear()


def _missing_option(message: str) -> str:
    found = re.search(r"Could not find '(.+)/([^/']+)'", message)
    if found is None:
        return message.splitlines()[0]
    group, name = found[1], found[2]
    options = re.findall(r"^\t(\S+)$", message.split("Config search path")[0], flags=re.MULTILINE)
    return (f"{group}={name}: {group} has no option {name}"
            f"{_did_you_mean(difflib.get_close_matches(name, options, SUGGESTIONS))}; its options are "
            f"{', '.join(options)} (giga-plugins lists every group's)")


def _unknown_key(message: str, overrides: list[str]) -> str:
    found = re.search(r"Could not override '([^']+)'", message)
    if found is None:
        return message.splitlines()[0]
    key = found[1]
    from giga.run_settings import RENAMED

    if key in RENAMED:
        return f"{key} is now {RENAMED[key]} (giga renamed it): write {RENAMED[key]}=..."
    parent, _, leaf = key.rpartition(".")
    from omegaconf import OmegaConf

    cfg = compose([o for o in overrides if override_key(o) != key])
    node = OmegaConf.select(cfg, parent) if parent else cfg
    names = [str(k) for k in node.keys() if not str(k).startswith("_")] if hasattr(node, "keys") else []
    known = [f"{parent}.{n}" if parent else n for n in difflib.get_close_matches(leaf, names, SUGGESTIONS)]
    where = parent if parent else "giga's config"
    if OmegaConf.get_type(node) not in (dict, None):  # a component's schema: there is nothing to add
        return f"{key}: {where} has no setting {leaf}{_did_you_mean(known)}; its settings are {', '.join(names)}"
    return f"{key}: {where} has no setting {leaf}{_did_you_mean(known)}; +{key}=... would add one"


_TYPE_NAMES = {"Integer": "an integer", "Float": "a number", "bool": "true or false", "String": "a string"}


def _wrong_value(exc: Exception) -> str | None:
    """A value the component's schema refuses (``giga.schemas``), as one sentence naming the key."""
    from omegaconf.errors import ValidationError

    cause = exc.__cause__
    while cause is not None and not isinstance(cause, ValidationError):
        cause = cause.__cause__
    if cause is None or not cause.full_key:
        return None
    wanted = re.search(r"could not be converted to (\w+)|is not a valid (bool)", str(cause))
    if wanted is None:  # a group given a single value, or an option given where a setting is
        return f"{cause.full_key}: {str(cause).splitlines()[0]}"
    name = wanted[1] or wanted[2]
    return f"{cause.full_key} must be {_TYPE_NAMES.get(name, name)}, got {cause.value!r}{_spelling(cause.value, name)}"


def _spelling(value, kind: str) -> str:
    """YAML writes infinity .inf, which Hydra's command line reads as a string: say how it is written there."""
    if kind == "Float" and isinstance(value, str) and value.lower().lstrip("+-") in (".inf", ".nan"):
        return f" (on the command line write {value.replace('.', '')}: Hydra reads {value} there as a string)"
    return ""


def _did_you_mean(close: list[str]) -> str:
    return f" (did you mean {' or '.join(close)}?)" if close else ""


def override_key(arg: str) -> str:
    """The key an override sets: ``+tracker.x=1`` -> ``tracker.x``."""
    return arg.partition("=")[0].lstrip("+~")
