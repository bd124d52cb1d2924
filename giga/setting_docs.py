"""What each setting means, read from the comments beside it in the code (the one place it is written).

A constructor parameter or a settings-group field is documented by a comment on its own line
(``min_matches: int = 30,  # fewer matches: the frame is lost``) or by the comment lines right
above it, as tyro and nerfstudio read a dataclass's fields. ``giga-plugins --settings OPTION``
prints them beside the values an option composes to.
"""

from __future__ import annotations

import dataclasses
import inspect
import io
import re
import tokenize
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

_NAMED = re.compile(r"^\s*(\w+)\s*[:=]")


def parameter_docs(cls: type) -> dict[str, str]:
    """Parameter -> its comment, over the constructors ``giga.schemas.parameters`` follows."""
    docs: dict[str, str] = {}
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None or klass is object:
            continue
        try:
            lines, _ = inspect.getsourcelines(init)
        except (OSError, TypeError):
            continue
        for name, doc in _commented_names(_signature(lines)).items():
            docs.setdefault(name, doc)
        if "**" not in "".join(_signature(lines)):
            break
    return docs


def field_docs(group: type) -> dict[str, str]:
    """A settings group's field -> its comment."""
    try:
        lines, _ = inspect.getsourcelines(group)
    except (OSError, TypeError):
        return {}
    body = []
    for line in lines[1:]:
        if line.lstrip().startswith(("def ", "@")):
            break  # methods follow the fields
        body.append(line)
    names = {f.name for f in dataclasses.fields(group)}
    return {k: v for k, v in _commented_names(body).items() if k in names}


def _signature(lines: list[str]) -> list[str]:
    """The lines of a ``def``'s parameter list (from its opening bracket to the one that closes it)."""
    first = lines[0][lines[0].index("(") + 1:]
    depth, out = 1, []
    for line in [first, *lines[1:]]:
        out.append(line)
        depth += _code(line).count("(") - _code(line).count(")")
        if depth <= 0:
            break
    return out


def _commented_names(lines: list[str]) -> dict[str, str]:
    docs, above = {}, []
    for line in lines:
        code, comment = _code(line), _comment(line)
        if not code.strip():
            above = [*above, comment] if comment else []
            continue
        named = _NAMED.match(code)
        if named:
            text = " ".join(part for part in (*above, comment) if part)
            if text:
                docs[named[1]] = text
        above = []
    return docs


def _code(line: str) -> str:
    return line[:_comment_start(line)]


def _comment(line: str) -> str:
    start = _comment_start(line)
    return line[start:].lstrip("#").strip() if start < len(line) else ""


def _comment_start(line: str) -> int:
    """Where a line's comment begins (a ``#`` outside strings), else its length."""
    try:
        for token in tokenize.generate_tokens(io.StringIO(line).readline):
            if token.type == tokenize.COMMENT:
                return token.start[1]
    except (tokenize.TokenError, IndentationError, SyntaxError):
        pass
    return len(line)


@dataclasses.dataclass(frozen=True)
class SettingRow:
    key: str  # dotted, within the option (``scale.min_row``)
    value: Any  # as the option composes it
    default: Any  # the class's (differs from value where the option's YAML or a preset changes it)
    doc: str
    component: bool = False  # a nested component (value: its class), with settings of its own


def setting_rows(node: DictConfig) -> list[SettingRow]:
    """Every setting of a composed component node, with its class default and what it means; a
    nested component (``tracker.features``) is one row naming its class."""
    from hydra.utils import get_object

    from giga.schemas import parameters

    cls = get_object(node["_target_"])
    docs, params = parameter_docs(cls), parameters(cls)
    rows = []
    for key, value in node.items_ex(resolve=False):
        if key == "_target_" or key not in params:
            continue
        default = params[key].default
        if isinstance(value, DictConfig) and "_target_" in value:
            rows.append(SettingRow(str(key), value["_target_"], None, docs.get(key, ""), component=True))
        elif isinstance(value, DictConfig) and dataclasses.is_dataclass(default):
            rows += _group_rows(str(key), value, default, docs.get(key, ""))
        else:
            rows.append(SettingRow(str(key), _plain(value), default, docs.get(key, "")))
    return rows


def _group_rows(prefix: str, node: DictConfig, default: Any, doc: str) -> list[SettingRow]:
    docs = field_docs(type(default))
    rows = []
    for f in dataclasses.fields(default):
        value, field_default = node.get(f.name), getattr(default, f.name)
        if isinstance(value, DictConfig) and dataclasses.is_dataclass(field_default):
            rows += _group_rows(f"{prefix}.{f.name}", value, field_default, docs.get(f.name, ""))
        else:
            rows.append(SettingRow(f"{prefix}.{f.name}", _plain(value), field_default, docs.get(f.name, "")))
    return rows


def _plain(value: Any) -> Any:
    return OmegaConf.to_container(value, resolve=False) if isinstance(value, (DictConfig, ListConfig)) else value
