"""Reading a YAML config file into a strict :class:`Section` (the only place configs are parsed).

A config file is untrusted input. Before PyYAML builds a single Python object the text is
checked, so that no file can make the parser recurse, allocate or guess:

* at most :data:`MAX_BYTES` of UTF-8 text (a BOM is accepted);
* at most :data:`MAX_DEPTH` levels of nesting (PyYAML's composer recurses once per level) and
  :data:`MAX_NODES` nodes (scalars, lists, mappings);
* no anchors or aliases: an alias bomb expands a few lines into gigabytes, and configs have no
  use for them (write the values out);
* every key a plain string (``1:``, ``on:`` or ``null:`` are read by YAML as a number, a boolean
  or None), and no key twice in a mapping (YAML would keep the last value silently);
* every number at most :data:`MAX_NUMBER_CHARS` characters (a 5000-digit integer is refused
  with the field's name, before Python's integer conversion would raise).

Numbers in exponent notation without a dot (``1e-3``) are read as floats, as YAML 1.2 does
(PyYAML's YAML 1.1 rules would make them strings).
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section, excerpt

MAX_BYTES = 1 << 20  # 1 MiB: the largest shipped config is 3 kB
MAX_DEPTH = 50  # nesting levels of lists and mappings
MAX_NODES = 100_000  # scalars, lists and mappings in one document
MAX_NUMBER_CHARS = 40  # a double needs at most 24 (shortest repr); Python refuses ints of 4300 digits
_NUMBER_TAGS = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads ``1e-3`` as a float."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))

_STR = "tag:yaml.org,2002:str"
_KEY_KINDS = {"tag:yaml.org,2002:int": "an integer", "tag:yaml.org,2002:float": "a number",
              "tag:yaml.org,2002:bool": "a boolean", "tag:yaml.org,2002:null": "null",
              "tag:yaml.org,2002:timestamp": "a date"}


def _line(mark) -> str:
    return f"line {mark.line + 1}" if mark is not None else "unknown line"


def _check_events(text: str, source: str) -> None:
    """Depth, node count and aliases, from PyYAML's event stream (its parser does not recurse)."""
    depth = nodes = 0
    try:
        for event in yaml.parse(text, Loader=_Loader):
            if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None) is not None:
                kind = "alias *" if isinstance(event, yaml.AliasEvent) else "anchor &"
                raise ConfigError(source, f"{_line(event.start_mark)}: YAML {kind}{excerpt(event.anchor, 40, quote=False)} "
                                          "is not supported in configs (aliases can expand without bound); "
                                          "write the values out")
            if isinstance(event, (yaml.ScalarEvent, yaml.SequenceStartEvent, yaml.MappingStartEvent)):
                nodes += 1
                if nodes > MAX_NODES:
                    raise ConfigError(source, f"{_line(event.start_mark)}: more than {MAX_NODES} values; "
                                              "a config is at most that large")
            if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
                depth += 1
                if depth > MAX_DEPTH:
                    raise ConfigError(source, f"{_line(event.start_mark)}: nested deeper than {MAX_DEPTH} levels")
            elif isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
                depth -= 1
    except yaml.YAMLError as exc:
        raise ConfigError(source, _yaml_reason(exc)) from None


def _yaml_reason(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None)
    if problem:
        context = getattr(exc, "context", None)
        return f"invalid YAML at {_line(mark)}: {problem}" + (f" ({context})" if context else "")
    return f"invalid YAML: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"


def _field(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _check_keys(node: yaml.Node, path: str) -> None:
    """Every mapping key a string, none twice, every number at most MAX_NUMBER_CHARS long; recursion is
    bounded by MAX_DEPTH."""
    if isinstance(node, yaml.ScalarNode) and node.tag in _NUMBER_TAGS and len(node.value) > MAX_NUMBER_CHARS:
        raise ConfigError(path or "<root>", f"{_line(node.start_mark)}: a number written with {len(node.value)} "
                                            f"characters; numbers in a config have at most {MAX_NUMBER_CHARS}")
    if isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _check_keys(item, f"{path}[{i}]")
    elif isinstance(node, yaml.MappingNode):
        seen: dict[str, yaml.Node] = {}
        for key, value in node.value:
            if not isinstance(key, yaml.ScalarNode) or key.tag != _STR:
                kind = _KEY_KINDS.get(key.tag, "a list or mapping") if isinstance(key, yaml.ScalarNode) \
                    else "a list or mapping"
                shown = excerpt(key.value, 40) if isinstance(key, yaml.ScalarNode) else "?"
                raise ConfigError(path or "<root>", f"{_line(key.start_mark)}: key {shown} is read as {kind}; "
                                                    "keys must be strings (quote it)")
            if key.value in seen:
                raise ConfigError(_field(path, excerpt(key.value, 60, quote=False)),
                                  f"is given twice ({_line(seen[key.value].start_mark)} and {_line(key.start_mark)}); "
                                  "YAML would silently keep the last one")
            seen[key.value] = key
            _check_keys(value, _field(path, key.value))


def parse_yaml(text: str, source: str) -> Section:
    """Parse config text; ``source`` names it in errors. Every refusal is a ConfigError."""
    if len(text) > MAX_BYTES:
        raise ConfigError(source, f"is {len(text)} characters long; a config is at most {MAX_BYTES} bytes")
    _check_events(text, source)
    try:
        node = yaml.compose(text, Loader=_Loader)
        if node is None:
            return Section(None, "")
        _check_keys(node, "")
        data = _Loader("").construct_document(node)
    except yaml.YAMLError as exc:
        raise ConfigError(source, _yaml_reason(exc)) from None
    return Section(data, "")


def show_path(path) -> str:
    """A path as it appears in messages: cut in the middle when it is long."""
    text = str(path)
    return text if len(text) <= 80 else f"{text[:50]}...{text[-25:]}"


def load_yaml(path: Path) -> Section:
    """Read a config file into a :class:`Section`."""
    path = Path(path)
    source = show_path(path)
    try:
        if path.is_dir():
            raise ConfigError(source, "is a folder, not a config file")
        if not path.is_file():
            raise ConfigError(source, "config file not found")
        with open(path, "rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ConfigError(source, f"cannot be read: {exc.strerror or exc}") from None
    if len(raw) > MAX_BYTES:
        raise ConfigError(source, f"is larger than {MAX_BYTES} bytes; a config is at most that large")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(source, f"is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
                                  "save it as UTF-8") from None
    return parse_yaml(text, source)
