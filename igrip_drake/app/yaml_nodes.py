"""Checks YAML against a dataclass schema node by node, before Drake's
``yaml_load_typed`` reads it, so that what it would take wrongly or report
without a place is one line with the line and column.

``yaml_load_typed`` is strict about keys, but it iterates a string given
for a list (``position: '102'`` becomes [1, 0, 2], ``hands: right`` the
letters of "right"), converts a string like ``1e400`` to inf, lets NaN
through, and raises PyYAML's multi-line errors (a syntax error, a
``!!python/...`` tag) as they come. `CheckYamlNodes` composes the document
(no object is constructed) and walks it with the schema: a syntax error, a
tag the schema has no use for, a scalar where a list or a mapping goes (or
the reverse), and a number that is not finite (or too large for a float)
raise YamlNodeError "LINE:COLUMN: FIELD: what is wrong". Unknown keys and
the rest are left to ``yaml_load_typed``. An empty document (nothing but
blanks and comments), which the loader takes as no data, is an error too.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Collection, Mapping
from pathlib import Path

import yaml

_CORE_KINDS = "str int float bool null seq map binary timestamp".split()
_CORE_TAGS = frozenset(f"tag:yaml.org,2002:{kind}" for kind in _CORE_KINDS)


class YamlNodeError(ValueError):
    """A YAML document that does not fit its schema: "LINE:COLUMN: FIELD:
    what is wrong" (line and column from 1)."""


def CheckYamlNodes(
    text: str,
    schema: type,
    *,
    child_name: str | None = None,
    infinite_ok: Collection[str] = (),
    document: str = "document",
) -> None:
    """Checks `text` against the dataclass `schema` (or its `child_name`
    entry's), as described in the module docstring.

    Args:
      text: the YAML document.
      schema: the dataclass it is read into.
      child_name: the top-level key holding the schema's data, if any; a
        missing key is left to the loader.
      infinite_ok: field paths (e.g. "estimator.intent_metrics.distance_threshold")
        whose float may be ±inf.
      document: what the text is, for the message of an empty one (e.g.
        "scenario").

    Raises:
      YamlNodeError: the first problem, in one line; an empty document (no
        node: nothing, or only blanks and comments) is one too, since the
        loader would take it as no data at all.
    """
    loader = yaml.SafeLoader(text)
    try:
        root = loader.get_single_node()
    except yaml.MarkedYAMLError as e:
        raise YamlNodeError(_SyntaxMessage(e)) from None
    except yaml.YAMLError as e:
        raise YamlNodeError(" ".join(str(e).split())) from None
    try:
        if root is None:  # nothing but blanks and comments (or nothing)
            raise YamlNodeError(
                f"1:1: the {document} is empty: expected a mapping of its fields"
            )
        walker = _Walker(loader, set(infinite_ok))
        if child_name is not None:
            root = walker.Child(root, child_name)
            if root is None:
                return
        walker.Walk(root, schema, "")
    finally:
        loader.dispose()


def _SyntaxMessage(e: yaml.MarkedYAMLError) -> str:
    mark = e.problem_mark or e.context_mark
    where = f"{mark.line + 1}:{mark.column + 1}: " if mark is not None else ""
    problem = e.problem or "invalid YAML"
    context = f" ({e.context})" if e.context else ""
    return f"{where}{problem}{context}"


def _Describe(node: yaml.Node) -> str:
    if isinstance(node, yaml.ScalarNode):
        value = node.value if len(node.value) <= 40 else node.value[:37] + "..."
        return repr(value)
    return "a list" if isinstance(node, yaml.SequenceNode) else "a mapping"


class _Walker:
    """Walks a composed document along a schema (see CheckYamlNodes)."""

    def __init__(self, loader: yaml.SafeLoader, infinite_ok: set[str]):
        self._loader = loader
        self._infinite_ok = infinite_ok

    def Fail(self, node: yaml.Node, field: str, message: str) -> typing.NoReturn:
        mark = node.start_mark
        at = f"{field}: " if field else ""
        raise YamlNodeError(f"{mark.line + 1}:{mark.column + 1}: {at}{message}")

    def Items(self, node: yaml.MappingNode) -> list[tuple[str, yaml.Node]]:
        """A mapping's (key, value) pairs, merge keys (`<<: *anchor`) applied."""
        try:
            self._loader.flatten_mapping(node)
        except yaml.MarkedYAMLError as e:
            raise YamlNodeError(_SyntaxMessage(e)) from None
        return [(k.value, v) for k, v in node.value if isinstance(k, yaml.ScalarNode)]

    def Child(self, root: yaml.Node, name: str) -> yaml.Node | None:
        if not isinstance(root, yaml.MappingNode):
            self.Fail(root, "", f"expected a mapping, got {_Describe(root)}")
        return dict(self.Items(root)).get(name)

    def Walk(self, node: yaml.Node, schema, field: str) -> None:
        """Checks `node` against `schema`, the value of `field`."""
        self._CheckTag(node, schema, field)
        origin, args = typing.get_origin(schema), typing.get_args(schema)
        if origin in (typing.Union, types.UnionType):
            self._WalkUnion(node, args, field)
        elif origin is list:
            self._Expect(node, yaml.SequenceNode, field, "a list")
            for i, item in enumerate(node.value):
                self.Walk(item, args[0], f"{field}[{i}]")
        elif origin in (dict, Mapping):
            self._Expect(node, yaml.MappingNode, field, "a mapping")
            for key, value in self.Items(node):
                self.Walk(value, args[1], f"{field}.{key}" if field else key)
        elif dataclasses.is_dataclass(schema):
            self._Expect(node, yaml.MappingNode, field, "a mapping")
            hints = typing.get_type_hints(schema)
            for key, value in self.Items(node):
                if key in hints:
                    self.Walk(value, hints[key], f"{field}.{key}" if field else key)
        elif schema in (float, int):
            self._WalkNumber(node, schema, field)
        elif schema in (str, bool, bytes, Path):
            self._Expect(node, yaml.ScalarNode, field, "a single value")

    def _CheckTag(self, node: yaml.Node, schema, field: str) -> None:
        tag = node.tag
        if tag in _CORE_TAGS or (tag.startswith("!") and _IsUnion(schema)):
            return
        shown = tag.replace("tag:yaml.org,2002:", "!!", 1)
        self.Fail(node, field, f"the tag {shown} is not allowed here")

    def _Expect(self, node: yaml.Node, kind: type, field: str, what: str) -> None:
        if not isinstance(node, kind):
            self.Fail(node, field, f"expected {what}, got {_Describe(node)}")

    def _WalkUnion(self, node: yaml.Node, options: tuple, field: str) -> None:
        options = tuple(o for o in options if o is not type(None))
        if node.tag == "tag:yaml.org,2002:null":
            return
        if node.tag.startswith("!"):
            names = {getattr(o, "__name__", ""): o for o in options}
            chosen = names.get(node.tag[1:])
            if chosen is None:
                known = ", ".join(f"!{n}" for n in names)
                self.Fail(node, field, f"expected one of {known}, got {node.tag}")
            self.Walk(_Untagged(node), chosen, field)
        elif len(options) == 1 or isinstance(node, yaml.MappingNode):
            self.Walk(node, options[0], field)

    def _WalkNumber(self, node: yaml.Node, schema: type, field: str) -> None:
        self._Expect(node, yaml.ScalarNode, field, "a number")
        value = self._loader.construct_object(node)
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            return  # the loader reports the type
        try:
            number = float(value)
        except OverflowError:
            self.Fail(node, field, f"{_Describe(node)} is too large for a number")
        except ValueError:
            self.Fail(node, field, f"expected a number, got {_Describe(node)}")
        if math.isnan(number) or (
            math.isinf(number) and (schema is int or field not in self._infinite_ok)
        ):
            self.Fail(node, field, f"expected a finite number, got {_Describe(node)}")


def _IsUnion(schema) -> bool:
    return typing.get_origin(schema) in (typing.Union, types.UnionType)


def _Untagged(node: yaml.Node) -> yaml.Node:
    """The node with its `!Tag` replaced by its kind's core tag."""
    kind = {yaml.MappingNode: "map", yaml.SequenceNode: "seq"}.get(type(node), "str")
    copy = type(node)(f"tag:yaml.org,2002:{kind}", node.value)
    copy.start_mark, copy.end_mark = node.start_mark, node.end_mark
    return copy
