"""Read a scenario file, apply command-line overrides, validate, and report errors by key path.

Errors read like ``atmosphere.thermals.count: must be >= 0, got -2``: the dotted key path, what was
expected, and the bad value. YAML syntax errors give the line and column, a key given twice in one
mapping (which ``yaml.safe_load`` would silently resolve to the last value) the lines of both.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from soarlab.errors import ScenarioError
from soarlab.scenario.schema import Scenario


def _num(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


_EXPECTATIONS = {
    "greater_than": lambda ctx: f"must be > {_num(ctx['gt'])}",
    "greater_than_equal": lambda ctx: f"must be >= {_num(ctx['ge'])}",
    "less_than": lambda ctx: f"must be < {_num(ctx['lt'])}",
    "less_than_equal": lambda ctx: f"must be <= {_num(ctx['le'])}",
    "missing": lambda ctx: "missing required key",
    "extra_forbidden": lambda ctx: "unknown key",
    "finite_number": lambda ctx: "must be a finite number",
    "float_parsing": lambda ctx: "expected a number",
    "float_type": lambda ctx: "expected a number",
    "int_parsing": lambda ctx: "expected an integer",
    "int_type": lambda ctx: "expected an integer",
    "int_from_float": lambda ctx: "expected an integer",
    "bool_parsing": lambda ctx: "expected true or false",
    "bool_type": lambda ctx: "expected true or false",
    "string_type": lambda ctx: "expected a string",
    "dict_type": lambda ctx: "expected a mapping of keys",
    "model_type": lambda ctx: "expected a mapping of keys",
    "tuple_type": lambda ctx: "expected a list",
    "too_short": lambda ctx: f"expected {ctx.get('min_length')} items",
    "too_long": lambda ctx: f"expected {ctx.get('max_length')} items",
    "literal_error": lambda ctx: f"expected {ctx['expected']}",
    "string_pattern_mismatch": lambda ctx: f"must match {ctx['pattern']}",
    "string_too_short": lambda ctx: "must not be empty",
}


def format_validation_error(error: ValidationError, source: str) -> str:
    """One line per problem: ``key.path: expectation, got value``."""
    lines = [f"{source}: invalid scenario ({error.error_count()} problem(s))"]
    for item in error.errors():
        path = ".".join(str(part) for part in item["loc"])
        kind = item["type"]
        if kind == "value_error":
            message = str(item["ctx"]["error"]) if "ctx" in item else item["msg"]
            # A check across keys (a model validator) has no path of its own; its message names the keys.
            lines.append(f"  {path}: {message}" if path else f"  {message}")
            continue
        path = path or "(top level)"
        describe = _EXPECTATIONS.get(kind)
        expectation = describe(item.get("ctx", {})) if describe else item["msg"]
        if kind == "missing":
            lines.append(f"  {path}: {expectation}")
        else:
            lines.append(f"  {path}: {expectation}, got {item['input']!r}")
    return "\n".join(lines)


def parse_override(text: str, origin: str = "--set") -> tuple[list[str], Any]:
    """``controller.params.epsilon=0.05`` -> (["controller", "params", "epsilon"], 0.05).

    The value is read as YAML, so numbers, booleans, lists and null work as in a file. Errors name
    ``origin``: where the override was written (the command line's ``--set``, a sweep file's key).
    """
    key, sep, raw = text.partition("=")
    path = key.strip().split(".")
    if not sep or not all(path):
        raise ScenarioError(f"{origin}: expected KEY.PATH=VALUE, got {text!r}")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as error:
        raise ScenarioError(f"{origin} {key}: value {raw!r} is not valid YAML ({error})") from None
    return path, value


def apply_overrides(
    raw: Mapping[str, Any], overrides: Iterable[str], origin: str = "--set"
) -> dict[str, Any]:
    """A copy of ``raw`` with each ``KEY.PATH=VALUE`` set, creating intermediate mappings."""
    result = copy.deepcopy(dict(raw))
    for text in overrides:
        path, value = parse_override(text, origin)
        node = result
        for depth, part in enumerate(path[:-1]):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                where = ".".join(path[: depth + 1])
                raise ScenarioError(f"{origin} {'.'.join(path)}: {where} is {child!r}, not a mapping of keys")
            node = child
        node[path[-1]] = value
    return result


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Parse a YAML file into a mapping; syntax errors name the file, line and column, duplicate keys
    their key paths and lines."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ScenarioError(f"{path}: cannot read scenario file ({error.strerror})") from None
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is not None:
            duplicates = duplicate_keys(node)
            if duplicates:
                head = f"{path}: {len(duplicates)} key(s) given twice in one mapping"
                raise ScenarioError("\n  ".join((head, *duplicates)))
        data = loader.construct_document(node) if node is not None else None
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        raise ScenarioError(f"{path}: YAML syntax error at {where}: {error.problem or error}") from None
    except yaml.YAMLError as error:
        raise ScenarioError(f"{path}: YAML error: {error}") from None
    finally:
        loader.dispose()
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: expected a mapping of keys at the top level, got {type(data).__name__}")
    return data


def duplicate_keys(root: yaml.Node) -> list[str]:
    """``key.path: duplicate key (lines a and b)`` for every key given twice in one mapping, in line order.

    Keys compare as their resolved tag and text (``seed`` and ``"seed"`` are the same key); a merge key
    (``<<``) is YAML's own way of overriding and is skipped. Lines are 1-based.
    """
    found: list[tuple[int, str]] = []
    stack: list[tuple[yaml.Node, tuple[str, ...]]] = [(root, ())]
    visited: set[int] = set()  # an alias is the same node object again
    while stack:
        node, where = stack.pop()
        if id(node) in visited:
            continue
        visited.add(id(node))
        if isinstance(node, yaml.SequenceNode):
            stack.extend((item, (*where, str(i))) for i, item in enumerate(node.value))
        elif isinstance(node, yaml.MappingNode):
            first: dict[tuple[str, str], yaml.Mark] = {}
            for key_node, value_node in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                text = key_node.value if isinstance(key_node, yaml.ScalarNode) else str(key_node.start_mark)
                key, mark = (key_node.tag, text), key_node.start_mark
                if key in first:
                    was = first[key]
                    lines = (
                        f"line {mark.line + 1}, columns {was.column + 1} and {mark.column + 1}"
                        if was.line == mark.line
                        else f"lines {was.line + 1} and {mark.line + 1}"
                    )
                    found.append((mark.line, f"{'.'.join((*where, text))}: duplicate key ({lines})"))
                else:
                    first[key] = mark
                stack.append((value_node, (*where, text)))
    return [message for _, message in sorted(found)]


def validate_mapping(raw: Mapping[str, Any], source: str = "scenario") -> Scenario:
    try:
        return Scenario.model_validate(raw)
    except ValidationError as error:
        raise ScenarioError(format_validation_error(error, source)) from None


def load_scenario(
    path: str | Path,
    overrides: Iterable[str] = (),
    *,
    seed: int | None = None,
    backend: str | None = None,
) -> Scenario:
    """Read, override and validate a scenario file. ``seed``/``backend`` are shortcuts for ``--set``."""
    raw = apply_overrides(read_yaml(path), overrides)
    if seed is not None:
        raw["seed"] = seed
    if backend is not None:
        raw["backend"] = backend
    return validate_mapping(raw, str(path))


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The resolved scenario as plain data (for manifests), in schema order."""
    return scenario.model_dump(mode="json")
