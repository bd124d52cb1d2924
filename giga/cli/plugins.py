"""``giga-plugins``: what is installed, per interface, and where it comes from."""

from __future__ import annotations

import argparse
import difflib
import inspect
import json
import sys


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="giga-plugins", description=__doc__)
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.add_argument("--check", nargs="*", metavar="GROUP",
                        help="build every component option (of these groups; none named: all) as a run on the "
                             "embedded data would, and say which cannot run here, why, and what runs instead")
    parser.add_argument("--settings", metavar="GROUP/OPTION",
                        help="every setting of one option (tracker/dfvo, tracker/features/sift): the value it "
                             "composes to, the class default where that differs, and what the setting means")
    args = parser.parse_args(argv)
    if args.check is not None:
        return _check(args.check)
    if args.settings is not None:
        return _settings(args.settings)

    from giga.plugins.catalog import EXTERNAL, GROUPS, list_options
    from giga.plugins.manager import load_plugins

    loaded = load_plugins()
    options = list_options()
    installed = {(o.group, o.name) for o in options}
    missing = {k: v for k, v in EXTERNAL.items() if k not in installed}
    if args.json:
        print(json.dumps({
            "plugins": loaded.distributions,
            "failed": loaded.failures,
            "options": [o.__dict__ for o in options],
            "not_installed": [{"group": g, "name": n, "install": how} for (g, n), how in missing.items()],
        }, indent=2))
        return 0
    print("plugins: " + ", ".join(f"{name} ({dist})" for name, dist in loaded.distributions.items()))
    for name, error in loaded.failures.items():
        print(f"  FAILED to load {name}: {error}")
    for group in GROUPS:
        rows = [o for o in options if o.group == group]
        print(f"\n{group}:")
        for o in rows:
            target = o.target or "-"
            print(f"  {o.name:<18} {target:<58} [{o.distribution}]" + (f"  {o.summary}" if o.summary else ""))
        for (g, n), how in missing.items():
            if g == group:
                print(f"  {n:<18} (not installed) {how}")
    return 0


def _check(groups: list[str]) -> int:
    """Each component option of ``groups`` (all when empty): runs here, or the fallback a run would take and why."""
    from giga.build import build_option, capabilities, instantiate
    from giga.cli.overrides import compose
    from giga.errors import GigaError
    from giga.interfaces import INTERFACES
    from giga.plugins.catalog import list_options

    unknown = sorted(set(groups) - set(INTERFACES))
    if unknown:
        print(f"giga-plugins: error: --check {' '.join(unknown)}: the component groups are {', '.join(INTERFACES)}",
              file=sys.stderr)
        return 2
    have = capabilities(instantiate(compose([]).data, "data"))
    options = list_options()
    for group in groups or INTERFACES:
        print(f"\n{group}:")
        for option in [o.name for o in options if o.group == group and o.name != "none"]:
            try:
                component, fallback = build_option(group, option, compose([f"{group}={option}"]),
                                                   lambda g, name: compose([f"{g}={name}"])[g], have)
            except GigaError as exc:
                print(f"  {option:<18} cannot run here: {exc}")
                continue
            if component is not None:
                component.close()
            if fallback is None:
                print(f"  {option:<18} runs here")
            else:
                print(f"  {option:<18} falls back to {group}={fallback.used}: {fallback.reason}")
    return 0


def _settings(option: str) -> int:
    """Print every setting of ``group/option`` as it composes, with its meaning."""
    from giga.cli.overrides import compose
    from giga.errors import ConfigError
    from giga.plugins.catalog import list_options
    from giga.setting_docs import setting_rows

    group, _, name = option.replace("=", "/").rpartition("/")
    known = {f"{o.group}/{o.name}": o for o in list_options() if o.target}
    if f"{group}/{name}" not in known:
        close = difflib.get_close_matches(f"{group}/{name}", known, 1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        print(f"giga-plugins: error: --settings {option}: no component option of that name{hint}; the options "
              f"with settings are {', '.join(sorted(known))}", file=sys.stderr)
        return 2
    from omegaconf import OmegaConf

    try:
        node = OmegaConf.select(compose([f"{group}={name}"]), group.replace("/", "."))
        rows = setting_rows(node)
    except (ConfigError, ImportError) as exc:
        print(f"giga-plugins: error: --settings {option}: {exc}", file=sys.stderr)
        return 2
    print(f"{group}={name}: {known[f'{group}/{name}'].target}")
    width = max((len(r.key) for r in rows), default=0)
    for r in rows:
        if r.component:
            value = f"{r.value} (a component: giga-plugins --settings {group}/{r.key}/OPTION)"
        else:
            value = _yaml(r.value) + ("" if _same(r.value, r.default) else f"  (class default {_yaml(r.default)})")
        print(f"  {r.key:<{width}}  {value}" + (f"\n  {'':<{width}}    {r.doc}" if r.doc else ""))
    return 0


def _yaml(value) -> str:
    if value is inspect.Parameter.empty:
        return "(none: required)"
    if isinstance(value, tuple):
        value = list(value)
    return json.dumps(value) if not isinstance(value, str) or not value else value


def _same(value, default) -> bool:
    return value == default or (isinstance(default, tuple) and value == list(default)) or (
        isinstance(value, str) and (value.startswith("${") or value == "???"))


if __name__ == "__main__":
    raise SystemExit(main())
