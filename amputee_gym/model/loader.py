"""Model files: the named YAML format, and the source program's numbered layout.

The named format is documented in ``docs/model_format.md``. The numbered layout
(docs/model_format.md, the source layout: ``elem, mat, lon, atta, fix, fixin, con_perm, con_temp, force_nc, ref,
position, slope``) is read by :func:`model_from_source_layout`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from ..finite import is_number
from .elements import (
    ELEMENT_TYPES,
    Actuator,
    Element,
    Fix,
    LinearConstraint,
    Pin,
    UnilateralConstraint,
    element_types,
    source_type_codes,
)
from .model import (
    MAX_ELEMENTS,
    MAX_ENTRIES,
    MAX_NODES,
    MAX_PARAMETER,
    MAX_TERMS,
    Model,
    ModelError,
    PlaceStep,
    Placing,
    check_name,
    check_size,
    names_repr,
    short_repr,
)
from .walker import WALKER_FIELDS, Walker, default_hip_node, make_leg

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"

_ANGLE_KEYS = {"alpha_deg": "alpha"}


def shipped_models() -> dict[str, Path]:
    """Model name -> path of the model files shipped in ``amputee_gym/models/`` (package data)."""
    return {p.stem: p for p in sorted(MODELS_DIR.glob("*.yaml"))}


def resolve_model_path(name_or_path: str | Path) -> Path:
    """A shipped model name or a path to a model file."""
    if not isinstance(name_or_path, (str, Path)) or not str(name_or_path) or "\0" in str(name_or_path):
        raise ModelError(f"model {short_repr(name_or_path)}: give a shipped model's name or the path of a .yaml "
                         "model file")
    p = Path(name_or_path)
    models = shipped_models()
    if str(name_or_path) in models and p.suffix == "":
        return models[str(name_or_path)]
    try:
        present = p.exists() or p.is_symlink()
    except OSError as exc:  # a name too long for the file system, say
        raise ModelError(f"model {short_repr(str(name_or_path))}: cannot be a path ({exc.strerror}); give a "
                         "shipped model's name or the path of a .yaml model file") from None
    if present:
        if p.suffix not in (".yaml", ".yml"):
            raise ModelError(f"{p}: is not a model file: model files end in .yaml or .yml")
        return p
    raise ModelError(
        f"model {short_repr(str(name_or_path))}: no such file, and not a shipped model; shipped models are "
        f"{sorted(models)}"
    )


#: the largest model file read [bytes]
MAX_MODEL_FILE_BYTES = 1 << 20
#: the most YAML nodes a model file may expand to, aliases followed
MAX_YAML_NODES = 100_000
#: the deepest nesting of YAML sequences and mappings in a model file (the shipped
#: models nest 5 deep); PyYAML composes nodes recursively, so deeper is refused first
MAX_YAML_DEPTH = 32

#: libyaml's parser where PyYAML was built with it (a hundred times faster than the
#: pure-Python one on a large file), else the pure-Python one
_BASE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _ModelYamlLoader(_BASE_LOADER):
    """PyYAML's safe loader, refusing a mapping that repeats a key."""

    def construct_mapping(self, node, deep=False):
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                raise yaml.constructor.ConstructorError(None, None, "a mapping key must be a plain value",
                                                        key_node.start_mark) from None
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {short_repr(key)} appears twice in one mapping (first on line {seen[key] + 1})",
                    key_node.start_mark)
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


def _expanded_size(node, memo: dict[int, int], limit: int) -> int:
    """The number of nodes ``node`` stands for with every alias expanded (memoised on
    node identity, so a shared subtree costs one visit)."""
    k = id(node)
    if k in memo:
        return memo[k]
    memo[k] = limit + 1  # a node that contains itself expands without end
    n = 1
    if isinstance(node, yaml.SequenceNode):
        for child in node.value:
            n += _expanded_size(child, memo, limit)
            if n > limit:
                break
    elif isinstance(node, yaml.MappingNode):
        for kn, vn in node.value:
            n += _expanded_size(kn, memo, limit) + _expanded_size(vn, memo, limit)
            if n > limit:
                break
    memo[k] = n
    return n


def yaml_problem(exc: yaml.YAMLError) -> str:
    """A YAML error in one line: where, and what."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    return f"{where}{problem}"


class YamlTextError(ValueError):
    """Text that YAML cannot read: its message is the problem in one line."""


def safe_load_text(text: str) -> Any:
    """``yaml.safe_load(text)``, with what stops it as one :class:`YamlTextError`: a syntax
    error ("not valid YAML: line L, column C: ..."), or an integer of more digits than
    Python converts ("holds a number YAML cannot read (...)")."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise YamlTextError(f"not valid YAML: {yaml_problem(exc)}") from None
    except ValueError as exc:
        raise YamlTextError(f"holds a number YAML cannot read ({' '.join(str(exc).split())})") from None


def _scan_events(text: str, path: Path | str, what: str = "a model file") -> None:
    """Walk the file's YAML events (an iterative parse: no recursion, no objects built)
    and refuse nesting deeper than :data:`MAX_YAML_DEPTH` or more than
    :data:`MAX_YAML_NODES` nodes before anything is composed."""
    depth = nodes = 0
    for ev in yaml.parse(text, Loader=_BASE_LOADER):
        if isinstance(ev, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            depth += 1
            if depth > MAX_YAML_DEPTH:
                raise ModelError(f"{path}: nested deeper than {MAX_YAML_DEPTH} levels (line {ev.start_mark.line + 1}); "
                                 f"{what} needs far fewer")
        elif isinstance(ev, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            depth -= 1
        if isinstance(ev, (yaml.ScalarEvent, yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            nodes += 1
            if nodes > MAX_YAML_NODES:
                raise ModelError(f"{path}: holds more than {MAX_YAML_NODES} YAML nodes; {what} needs far fewer")


def read_model_file(path: Path) -> Any:
    """The parsed YAML of a model file, within the limits: a regular file of at most
    :data:`MAX_MODEL_FILE_BYTES`, UTF-8 text, no repeated key, nesting at most
    :data:`MAX_YAML_DEPTH` deep, at most :data:`MAX_YAML_NODES` nodes with aliases
    expanded."""
    return read_yaml_file(path, "a model file")


def read_yaml_file(path: Path, what: str) -> Any:
    """The parsed YAML of ``what`` (a model file, a battery, a training config) at
    ``path``, within the model files' limits (:func:`read_model_file`); a
    :class:`ModelError` names the file and the limit."""
    try:
        st = path.stat()
    except OSError as exc:
        raise ModelError(f"{path}: cannot be read ({exc.strerror})") from None
    import stat as stat_mod

    if not stat_mod.S_ISREG(st.st_mode):
        raise ModelError(f"{path}: is not a regular file (a directory or a device); give {what}")
    if st.st_size > MAX_MODEL_FILE_BYTES:
        raise ModelError(f"{path}: is {st.st_size} bytes; {what} has at most {MAX_MODEL_FILE_BYTES} bytes")
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_MODEL_FILE_BYTES + 1)
    except OSError as exc:
        raise ModelError(f"{path}: cannot be read ({exc.strerror})") from None
    if len(raw) > MAX_MODEL_FILE_BYTES:
        raise ModelError(f"{path}: is larger than {MAX_MODEL_FILE_BYTES} bytes, the most {what} may have")
    if b"\0" in raw:
        raise ModelError(f"{path}: holds NUL bytes: not a text file; give {what} in YAML")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"{path}: is not UTF-8 text (byte {exc.start}); give {what} in YAML") from None
    return load_yaml_text(text, path, what)


def load_yaml_text(text: str, path: Path | str, what: str) -> Any:
    """``text`` parsed as YAML within the limits of :func:`read_model_file` (nesting,
    nodes with aliases expanded, no repeated key); ``path`` names it in a
    :class:`ModelError`."""
    try:
        _scan_events(text, path, what)
    except yaml.YAMLError as exc:
        if "maximum nesting depth" in str(getattr(exc, "problem", "")):  # libyaml's own limit, met while scanning ahead
            raise ModelError(f"{path}: nested deeper than {MAX_YAML_DEPTH} levels; {what} needs far "
                             "fewer") from None
        raise ModelError(f"{path}: not valid YAML: {yaml_problem(exc)}") from None
    loader = _ModelYamlLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        if _expanded_size(node, {}, MAX_YAML_NODES) > MAX_YAML_NODES:
            raise ModelError(f"{path}: expands to more than {MAX_YAML_NODES} YAML nodes with its aliases followed "
                             f"(an alias bomb?); {what} needs far fewer")
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise ModelError(f"{path}: not valid YAML: {yaml_problem(exc)}") from None
    except ValueError as exc:  # an integer of more digits than Python converts (as safe_load_text)
        raise ModelError(f"{path}: holds a number YAML cannot read ({' '.join(str(exc).split())})") from None
    finally:
        loader.dispose()


def load_model(name_or_path: str | Path, **overrides: Any) -> Model:
    """Load a model by shipped name or path; ``overrides`` replace top-level fields
    (e.g. ``slope_deg=4``)."""
    path = resolve_model_path(name_or_path)
    data = read_model_file(path)
    if not isinstance(data, dict):
        raise ModelError(f"{path}: the file must hold a mapping of fields, got {type(data).__name__}")
    data.update(overrides)
    if data.get("format") == "source":
        return model_from_source_layout(data, source=str(path))
    return model_from_dict(data, source=str(path))


def _str_or_none(src: str, where: str, key: str, v: Any) -> str | None:
    if v is not None and not isinstance(v, str):
        raise ModelError(f"{src}: {where}: {key} must be a name (a string), got {short_repr(v)}")
    return v


# ------------------------------------------------------------------------------------
# named format
# ------------------------------------------------------------------------------------
_TOP_KEYS = {
    "name", "description", "references", "format", "gravity", "slope_deg", "slope_rad", "nodes", "elements",
    "fix", "fixin", "feet", "constraints", "unilateral", "actuators", "placing", "initial_fixin", "initial_active", "walker", "contact",
}


def _num(src: str, where: str, key: Any, v: Any) -> float:
    """A finite number within ±:data:`~.model.MAX_PARAMETER` (within ±360 for a key
    ending in ``_deg``), as a float."""
    key = key if isinstance(key, str) and len(key) <= 100 else short_repr(key)  # a key from the file: bounded
    if not is_number(v):
        raise ModelError(f"{src}: {where}: {key} = {short_repr(v)} must be a finite number")
    if key.endswith("_deg") and abs(v) > 360.0:
        raise ModelError(f"{src}: {where}: {key} = {v} is out of range; angles in degrees lie in [-360, 360]")
    if abs(v) > MAX_PARAMETER:
        raise ModelError(f"{src}: {where}: {key} = {v!r} is out of range; model parameters lie within "
                         f"±{MAX_PARAMETER:g} (SI units)")
    return float(v)


def _mapping(src: str, where: str, v: Any) -> dict:
    if not isinstance(v, dict):
        raise ModelError(f"{src}: {where}: expected a mapping of fields, got {short_repr(v)}")
    return v


def _list(src: str, where: str, v: Any, limit: int | None = MAX_ENTRIES, name: str = "MAX_ENTRIES",
          unit: str = "entries") -> list:
    """A list (None: empty) of at most ``limit`` entries."""
    if v is None:
        return []
    if not isinstance(v, list):
        raise ModelError(f"{src}: {where}: expected a list, got {short_repr(v)}")
    if limit is not None:
        check_size(src, where, v, limit, unit, name)
    return v


def _text(src: str, key: str, v: Any) -> str:
    """A text field (``description``, ``references``): a string, or absent."""
    if v is None:
        return ""
    if not isinstance(v, str):
        raise ModelError(f"{src}: {key} must be a string (text), got {short_repr(v)}")
    return v


def _element(src: str, i: int, d: Any) -> Element:
    d = dict(_mapping(src, f"elements[{i}]", d))
    name = d.pop("name", None)
    if not isinstance(name, str) or not name:
        raise ModelError(f"{src}: elements[{i}]: needs a 'name' (a non-empty string)")
    check_name(src, "element name", name)
    where = f"element {name!r}"
    typ = d.pop("type", None)
    nodes = d.pop("nodes", None)
    if not isinstance(nodes, list) or not all(isinstance(n, str) for n in nodes):
        raise ModelError(f"{src}: {where}: 'nodes' must be a list of node names")
    if not isinstance(typ, str) or typ not in {t for t, _ in ELEMENT_TYPES}:
        raise ModelError(f"{src}: {where}: unknown element type {short_repr(typ)}; valid: {', '.join(element_types())}")
    cls = ELEMENT_TYPES.get((typ, len(nodes)))
    if cls is None:
        valid = sorted({f"{t} with {n} node(s)" for t, n in ELEMENT_TYPES})
        raise ModelError(f"{src}: {where}: type {typ!r} with {len(nodes)} node(s) is not an element; valid: {valid}")
    kwargs: dict[str, float] = {}
    for k, v in d.items():
        key = _ANGLE_KEYS.get(k, k) if isinstance(k, str) else k
        if key not in cls.PARAMS:
            valid = sorted(set(cls.PARAMS) - {"alpha"} | ({"alpha_deg"} if "alpha" in cls.PARAMS else set()))
            raise ModelError(f"{src}: {where}: unknown field {short_repr(k)} for type {typ}; valid: {valid}")
        val = _num(src, where, k, v)
        kwargs[key] = math.radians(val) if k.endswith("_deg") else val
    return cls(name=name, nodes=tuple(nodes), **kwargs)


def _terms(src: str, where: str, raw: Any) -> list[tuple[str, str, float]]:
    out = []
    for j, t in enumerate(_list(src, where, raw, MAX_TERMS, "MAX_TERMS", "terms")):
        t = _mapping(src, f"{where}.terms[{j}]", t)
        extra = set(t) - {"node", "coord", "coeff"}
        if extra:
            raise ModelError(f"{src}: {where}.terms[{j}]: unknown field(s) {short_repr(sorted(extra, key=repr))}; "
                             "valid: node, coord, coeff")
        out.append((t.get("node"), t.get("coord"), _num(src, where, "coeff", t.get("coeff", 1.0))))
    return out


def _offset(src: str, where: str, d: dict) -> float:
    if "offset_deg" in d and "offset" in d:
        raise ModelError(f"{src}: {where}: give 'offset' (SI) or 'offset_deg', not both")
    if "offset_deg" in d:
        return math.radians(_num(src, where, "offset_deg", d["offset_deg"]))
    return _num(src, where, "offset", d.get("offset", 0.0))


def _flag(src: str, where: str, key: str, v: Any) -> bool:
    """A true/false field."""
    if not isinstance(v, bool):
        raise ModelError(f"{src}: {where}: {key} = {short_repr(v)} must be true or false")
    return v


def _check_keys(src: str, where: str, d: dict, valid: set[str]) -> None:
    extra = set(d) - valid
    if extra:
        raise ModelError(f"{src}: {where}: unknown field(s) {short_repr(sorted(extra, key=repr))}; valid: "
                         f"{sorted(valid)}")


def _walker(src: str, raw: Any, feet: Any, elements: list[Element], actuators: list[Actuator]) -> Walker | None:
    """The ``walker:`` section as a :class:`Walker` (None when the file has none).

    Legs are keyed by their foot's name; a foot's ``leg:`` field is its leg's label
    (the foot's name when absent). Without ``hip_node`` the hip is
    :func:`~.walker.default_hip_node`; without ``torque_actuators``, every torque
    actuator in the file's order. The model's validation checks the rest."""
    labels = {}
    for i, p in enumerate(_list(src, "feet", feet)):
        if isinstance(p, dict) and "leg" in p:
            if not isinstance(p["leg"], str) or not p["leg"]:
                raise ModelError(f"{src}: feet[{i}]: leg = {short_repr(p['leg'])} must be a name (the leg's label)")
            check_name(src, f"feet[{i}]: leg", p["leg"])
            labels[p["name"]] = p["leg"]
    if raw is None:
        if labels:
            raise ModelError(f"{src}: feet: {sorted(labels)} give a leg label (leg:), but the file has no 'walker:' "
                             "section listing the legs; add one or drop the labels")
        return None
    w = _mapping(src, "walker", raw)
    _check_keys(src, "walker", w, set(WALKER_FIELDS))
    for key in ("legs", "leg_length_m"):
        if key not in w:
            raise ModelError(f"{src}: walker: needs '{key}'; fields are {list(WALKER_FIELDS)} "
                             "(legs: {foot: [thigh, shank, ..., foot element]}, leg_length_m: hip to foot [m])")
    legs_raw = w["legs"]
    if not isinstance(legs_raw, dict) or not legs_raw:
        raise ModelError(f"{src}: walker.legs: expected a mapping of foot name -> list of element names from "
                         f"thigh to foot, got {short_repr(legs_raw)}")
    check_size(src, "walker.legs", legs_raw, MAX_ENTRIES)
    legs = []
    for foot, segs in legs_raw.items():
        foot_s = str(foot) if isinstance(foot, (str, int, float)) and len(str(foot)) <= 100 else short_repr(foot)
        contacts: list[str] = []
        muscles: dict = {}
        if isinstance(segs, dict):  # a leg whose foot touches the ground through contact elements
            _check_keys(src, f"walker.legs.{foot_s}", segs, {"segments", "contacts", "muscles"})
            muscles = segs.get("muscles", {})
            if not isinstance(muscles, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                        for k, v in muscles.items()):
                raise ModelError(f"{src}: walker.legs.{foot_s}.muscles: expected a mapping of muscle role -> "
                                 f"muscle element name, got {short_repr(muscles)}")
            check_size(src, f"walker.legs.{foot_s}.muscles", muscles, MAX_ENTRIES)
            contacts = segs.get("contacts", [])
            if not isinstance(contacts, list) or not contacts or not all(isinstance(x, str) for x in contacts):
                raise ModelError(f"{src}: walker.legs.{foot_s}.contacts: expected a list of the foot's contact "
                                 f"element names (type G), got {short_repr(contacts)}")
            check_size(src, f"walker.legs.{foot_s}.contacts", contacts, MAX_ELEMENTS, "elements", "MAX_ELEMENTS")
            segs = segs.get("segments")
        if not isinstance(segs, list) or not all(isinstance(x, str) for x in segs):
            raise ModelError(f"{src}: walker.legs.{foot_s}: expected a list of element names from thigh to foot "
                             f"(or {{segments: [...], contacts: [...]}}), got {short_repr(segs)}")
        check_size(src, f"walker.legs.{foot_s}", segs, MAX_ELEMENTS, "elements", "MAX_ELEMENTS")
        legs.append(make_leg(labels.get(foot, foot_s), foot_s, segs, elements, contacts, muscles))
    for foot, label in labels.items():
        if foot not in legs_raw:
            raise ModelError(f"{src}: feet: foot {short_repr(foot)} gives the leg label {label!r}, but walker.legs "
                             f"lists no leg for it; legs are listed for {names_repr(sorted(map(str, legs_raw)))}")
    body_map = {}
    for key in ("parts", "joint_actuators"):
        raw_map = w.get(key, {})
        if not isinstance(raw_map, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                    for k, v in raw_map.items()):
            raise ModelError(f"{src}: walker.{key}: expected a mapping of role -> element name, got "
                             f"{short_repr(raw_map)}")
        check_size(src, f"walker.{key}", raw_map, MAX_ENTRIES)
        body_map[key] = tuple(raw_map.items())
    hip = w.get("hip_node", default_hip_node(elements, dict(body_map["parts"]).get("trunk")))
    torques = w.get("torque_actuators", [a.name for a in actuators if a.kind == "torque"])
    if not isinstance(torques, list) or not all(isinstance(x, str) for x in torques):
        raise ModelError(f"{src}: walker.torque_actuators: expected a list of actuator names, got "
                         f"{short_repr(torques)}")
    length = w["leg_length_m"]
    return Walker(legs=tuple(legs), hip_node=hip, symmetric=w.get("symmetric", False),
                  leg_length_m=float(length) if is_number(length) else length,
                  torque_actuators=tuple(torques), body_mass_kg=w.get("body_mass_kg"), height_m=w.get("height_m"),
                  parts=body_map["parts"], joint_actuators=body_map["joint_actuators"], source=src)


def model_from_dict(data: dict, source: str = "<memory>") -> Model:
    """Build a validated :class:`Model` from the named format (a parsed YAML mapping)."""
    src = source
    if not isinstance(data, dict):
        raise ModelError(f"{src}: the file must hold a mapping of fields (name, nodes, elements, ...), got "
                         f"{type(data).__name__}")
    if "meta" in data:
        raise ModelError(f"{src}: top level: unknown field 'meta'; the walker's description (legs, leg_length_m, "
                         f"symmetric, ...) is the 'walker:' section, with fields {list(WALKER_FIELDS)}")
    _check_keys(src, "top level", data, _TOP_KEYS)
    name = data.get("name") or Path(source).stem
    if not isinstance(name, str):
        raise ModelError(f"{src}: name must be a string, got {short_repr(name)}")
    check_name(src, "name", name)
    description = _text(src, "description", data.get("description"))
    _text(src, "references", data.get("references"))
    raw_elements = _list(src, "elements", data.get("elements"), None)
    check_size(src, "the model", raw_elements, MAX_ELEMENTS, "elements", "MAX_ELEMENTS", "a model has ")
    elements = [_element(src, i, d) for i, d in enumerate(raw_elements)]
    if not elements:
        raise ModelError(f"{src}: 'elements' must list at least one element")
    nodes = data.get("nodes")
    if nodes is None:
        # required, so that a misspelt node name is an error rather than a new node
        raise ModelError(f"{src}: 'nodes' must list every node name (each element's nodes refer to it)")
    nodes = _list(src, "nodes", nodes, None)
    check_size(src, "the model", nodes, MAX_NODES, "nodes", "MAX_NODES", "a model has ")
    if not all(isinstance(n, str) for n in nodes):
        raise ModelError(f"{src}: nodes must be a list of names (strings), got {short_repr(nodes)}")

    fixes = []
    for i, f in enumerate(_list(src, "fix", data.get("fix"))):
        f = _mapping(src, f"fix[{i}]", f)
        _check_keys(src, f"fix[{i}]", f, {"node", "coord", "value", "value_deg"})
        if "value" in f and "value_deg" in f:
            raise ModelError(f"{src}: fix[{i}]: give 'value' (SI) or 'value_deg', not both")
        val = math.radians(_num(src, f"fix[{i}]", "value_deg", f["value_deg"])) if "value_deg" in f else _num(
            src, f"fix[{i}]", "value", f.get("value", 0.0))
        fixes.append(Fix(node=f.get("node"), coord=f.get("coord"), value=val))

    pins = []
    for group, is_foot in (("fixin", False), ("feet", True)):
        for i, p in enumerate(_list(src, group, data.get(group))):
            p = _mapping(src, f"{group}[{i}]", p)
            _check_keys(src, f"{group}[{i}]", p, {"name", "node", "coords"} | ({"leg"} if is_foot else set()))
            if not isinstance(p.get("name"), str):
                raise ModelError(f"{src}: {group}[{i}]: needs a 'name' (a string)")
            coords = p.get("coords", ["x", "y"])
            if not isinstance(coords, list) or not all(isinstance(c, str) for c in coords) or len(coords) > 3 + 3:
                raise ModelError(f"{src}: {group}[{i}]: coords must be a list of x, y, theta, got {short_repr(coords)}")
            coords = tuple(coords)
            pins.append(Pin(name=p["name"], node=p.get("node"), coords=coords, is_foot=is_foot))

    lin = []
    for i, c in enumerate(_list(src, "constraints", data.get("constraints"))):
        c = _mapping(src, f"constraints[{i}]", c)
        _check_keys(src, f"constraints[{i}]", c, {"name", "terms", "offset", "offset_deg"})
        nm = c.get("name", f"constraint{i}")
        check_name(src, "constraint name", nm)
        lin.append(LinearConstraint(name=nm, terms=_terms(src, f"constraint {nm!r}", c.get("terms")),
                                    offset=_offset(src, f"constraint {nm!r}", c)))

    uni = []
    for i, u in enumerate(_list(src, "unilateral", data.get("unilateral"))):
        u = _mapping(src, f"unilateral[{i}]", u)
        _check_keys(src, f"unilateral[{i}]", u,
                    {"name", "terms", "offset", "offset_deg", "violated_when", "method", "K", "C", "release_with",
                     "push_only"})
        nm = u.get("name", f"unilateral{i}")
        check_name(src, "unilateral name", nm)
        w = f"unilateral {nm!r}"
        uni.append(UnilateralConstraint(
            name=nm, terms=_terms(src, w, u.get("terms")), offset=_offset(src, w, u),
            violated_when=u.get("violated_when", "negative"), method=u.get("method", "penalty"),
            K=_num(src, w, "K", u.get("K", 1000.0)), C=_num(src, w, "C", u.get("C", 1000.0)),
            release_with=u.get("release_with"), push_only=_flag(src, w, "push_only", u.get("push_only", False))))

    acts = []
    for i, a in enumerate(_list(src, "actuators", data.get("actuators"))):
        a = _mapping(src, f"actuators[{i}]", a)
        _check_keys(src, f"actuators[{i}]", a, {"name", "kind", "node", "reaction", "coord", "value", "limit"})
        if not isinstance(a.get("name"), str):
            raise ModelError(f"{src}: actuators[{i}]: needs a 'name' (a string)")
        check_name(src, "actuator name", a["name"])
        for key in ("kind", "node", "reaction", "coord"):
            _str_or_none(src, f"actuators[{i}]", key, a.get(key))
        w = f"actuator {a['name']!r}"
        acts.append(Actuator(name=a["name"], kind=a.get("kind", "torque"), node=a.get("node"),
                             reaction=a.get("reaction"), coord=a.get("coord", "theta"),
                             value=_num(src, w, "value", a.get("value", 0.0)),
                             limit=_num(src, w, "limit", a.get("limit", 0.0))))

    pl = _mapping(src, "placing", data.get("placing"))
    _check_keys(src, "placing", pl, {"ref", "chain", "rates", "velocities"})
    ref = _mapping(src, "placing.ref", pl.get("ref"))
    _check_keys(src, "placing.ref", ref, {"node", "x", "y", "theta_deg"})
    chain = []
    for i, st in enumerate(_list(src, "placing.chain", pl.get("chain"))):
        st = _mapping(src, f"placing.chain[{i}]", st)
        _check_keys(src, f"placing.chain[{i}]", st, {"element", "from", "to", "angle_deg"})
        chain.append(PlaceStep(element=st.get("element"), from_node=st.get("from"),
                               angle=math.radians(_num(src, f"placing.chain[{i}]", "angle_deg", st.get("angle_deg", 0.0))),
                               to_node=st.get("to")))
    raw_rates, raw_vels = pl.get("rates") or {}, pl.get("velocities") or {}
    if not isinstance(raw_rates, dict):
        raise ModelError(f"{src}: placing.rates: expected a mapping of element name to rate [rad/s], got "
                         f"{short_repr(raw_rates)}")
    if not isinstance(raw_vels, dict):
        raise ModelError(f"{src}: placing.velocities: expected a mapping of node name to [vx, vy] [m/s], got "
                         f"{short_repr(raw_vels)}")
    check_size(src, "placing.rates", raw_rates, MAX_ELEMENTS, "entries", "MAX_ELEMENTS")
    check_size(src, "placing.velocities", raw_vels, MAX_NODES, "entries", "MAX_NODES")
    rates = {k: _num(src, "placing.rates", k, v) for k, v in raw_rates.items()}
    vels = {}
    for k, v in raw_vels.items():
        if not (isinstance(v, list) and len(v) == 2):
            shown = k if isinstance(k, str) and len(k) <= 100 else short_repr(k)
            raise ModelError(f"{src}: placing.velocities.{shown}: expected [vx, vy] in m/s, got {short_repr(v)}")
        vels[k] = (_num(src, "placing.velocities", k, v[0]), _num(src, "placing.velocities", k, v[1]))
    placing = Placing(ref_node=ref.get("node"),
                      ref_xy=(_num(src, "placing.ref", "x", ref.get("x", 0.0)), _num(src, "placing.ref", "y", ref.get("y", 0.0))),
                      ref_theta=math.radians(_num(src, "placing.ref", "theta_deg", ref.get("theta_deg", 0.0))),
                      chain=chain, rates=rates, velocities=vels)
    if "slope_rad" in data and "slope_deg" in data:
        raise ModelError(f"{src}: give 'slope_deg' or 'slope_rad', not both")
    slope = _num(src, "top level", "slope_rad", data["slope_rad"]) if "slope_rad" in data else math.radians(
        _num(src, "top level", "slope_deg", data.get("slope_deg", 0.0)))
    contact = _mapping(src, "contact", data.get("contact") or {})
    _check_keys(src, "contact", contact, {"min_step_length_m", "arm_height_m"})
    initial: list[str] = []
    for key in ("initial_fixin", "initial_active"):
        v = data.get(key) or []
        v = [v] if isinstance(v, str) else v
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise ModelError(f"{src}: {key} must be a name or a list of names, got {short_repr(v)}")
        check_size(src, key, v, MAX_ENTRIES)
        initial += v
    return Model(
        name=name, nodes=nodes, elements=elements, placing=placing, fixes=fixes, pins=pins,
        linear_constraints=lin, unilateral=uni, actuators=acts, slope=slope,
        gravity=_num(src, "top level", "gravity", data.get("gravity", 9.81)),
        description=description.strip(), initial_pins=list(initial),
        source=source, walker=_walker(src, data.get("walker"), data.get("feet"), elements, acts),
        min_step_length=_num(src, "contact", "min_step_length_m", contact.get("min_step_length_m", 0.05)),
        arm_height=_num(src, "contact", "arm_height_m", contact.get("arm_height_m", 1e-4)),
    )


# ------------------------------------------------------------------------------------
# the source program's numbered layout (docs/model_format.md, the source layout)
# ------------------------------------------------------------------------------------
_DOF = {1: "x", 2: "y", 3: "theta"}


def _code_range(codes: list[int]) -> str:
    """``1-6`` for consecutive codes, else the codes listed."""
    if codes and codes == list(range(codes[0], codes[-1] + 1)) and len(codes) > 2:
        return f"{codes[0]}-{codes[-1]}"
    return " ".join(str(c) for c in codes)


def model_from_source_layout(data: dict, source: str = "<memory>") -> Model:
    """Import the source's numbered matrices (1-based node and row numbers).

    Layout, as this project reads the source's §4.4 (its Fig. 4.12 is lost):

    - ``elem``: rows ``[type, mat, lon, cg, n1, n2, atta]``; ``type`` is a letter
      (R F S D H O) or code 1–6 in that order (each element class's ``SOURCE_CODE``);
      ``mat``, ``lon``, ``atta`` are row numbers (0 = none). The element's nodes are
      n1, cg, n2 in that order with the zeros left out, and its class is the one
      registered for its type and that node count. R: cg, n1, n2 = c, a, b
      (n1 = n2 = 0 for a point mass). F with two nodes: cg = 0, n1 = p, n2 = t.
      H: n1, n2 the two nodes (cg = 0).
    - ``mat``: rows ``[m, J, c, k, L0, c2]`` (kg, kg·m², N·s/m, N/m, m, N·s/m); for O,
      c is c_flex and c2 is c_ext; for H, c is the friction. Each class's
      ``SOURCE_FIELDS`` says which columns of ``mat``, ``lon`` and ``atta`` it reads.
    - ``lon``: rows ``[la, lb]`` (m); for F with two nodes, ``[l]``.
    - ``atta``: rows ``[alpha_deg]``.
    - ``fix``: rows ``[node, dof, value]`` with dof 1 = x, 2 = y, 3 = θ (value in m or deg).
    - ``fixin``: rows ``[node, dof, ...]``: blocks that take their value when they
      become active. Rows of the same node form one block named ``fixin<node>``.
    - ``con_perm``: rows ``[n, cx, cy, cθ, m, cx, cy, cθ, offset]``.
    - ``con_temp``: rows ``[n, cx, cy, cθ, m, cx, cy, cθ, offset, C, K]`` (4.12–4.13);
      offsets are in degrees when only θ terms appear, else in m; violated when H < 0.
    - ``force_nc``: rows ``[node, dof, value]`` (N or N·m), constant forces.
    - ``ref``: ``[node, x, y, theta_deg]``; ``position``: rows
      ``[elem_row, from_node, second_node, angle_deg]``; ``slope`` in degrees.
    """
    src = source
    if not isinstance(data, dict):
        raise ModelError(f"{src}: the file must hold a mapping of fields, got {type(data).__name__}")

    def whole(where: str, key: str, v: Any) -> int:
        if not is_number(v) or v != int(v):
            raise ModelError(f"{src}: {where}: {key} = {short_repr(v)} must be a whole number")
        return int(v)

    def number(where: str, key: str, v: Any) -> float:
        return _num(src, where, key, v)

    def rows(key: str, width: int | None = None, names: str = "") -> list[list]:
        v = data.get(key) or []
        if not isinstance(v, list):
            raise ModelError(f"{src}: {key}: expected a list of rows, got {short_repr(v)}")
        if v and not isinstance(v[0], list):
            v = [v]
        check_size(src, key, v, MAX_ENTRIES, "rows")
        for r, row in enumerate(v, start=1):
            if not isinstance(row, list):
                raise ModelError(f"{src}: {key} row {r}: expected a list of numbers, got {short_repr(row)}")
            if width is not None and len(row) != width:
                raise ModelError(f"{src}: {key} row {r}: has {len(row)} columns; the layout has {width} {names}")
        return v

    def node(where: str, n: Any) -> str:
        return f"n{whole(where, 'node', n)}"

    def table_row(key: str, i: int, width: int, where: str) -> list[float]:
        m = rows(key)
        if not i:
            return [0.0] * width
        if not 1 <= i <= len(m):
            raise ModelError(f"{src}: {where}: {key} row {i}; {key} has {len(m)} rows")
        padded = (list(m[i - 1]) + [0.0] * width)[:width]
        return [number(f"{key} row {i}", f"column {c + 1}", x) for c, x in enumerate(padded)]

    codes = source_type_codes()
    letters = element_types()
    elements: list[dict] = []
    for r, row in enumerate(rows("elem", 7, "[type, mat, lon, cg, n1, n2, atta]"), start=1):
        where = f"elem row {r}"
        typ = row[0]
        if not isinstance(typ, str):
            try:
                typ = codes.get(typ, typ)
            except TypeError:  # an unhashable entry: named below as the bad type
                pass
        if not isinstance(typ, str) or typ not in letters:
            raise ModelError(f"{src}: {where}: type {short_repr(row[0])}; valid: letters {' '.join(letters)} "
                             f"or codes {_code_range(sorted(codes))}")
        mat, lon, atta = (whole(where, k, row[c]) for k, c in (("mat", 1), ("lon", 2), ("atta", 6)))
        if mat and not 1 <= mat <= len(rows("mat")):
            raise ModelError(f"{src}: elem refers to mat row {mat}; mat has {len(rows('mat'))} rows")
        m, J, c, k, L0, c2 = table_row("mat", mat, 6, where)
        la, lb = table_row("lon", lon, 2, where)
        cg, n1, n2 = (whole(where, k, row[c]) for k, c in (("cg", 3), ("n1", 4), ("n2", 5)))
        alpha = table_row("atta", atta, 1, where)[0]
        columns = {"m": m, "J": J, "c": c, "k": k, "L0": L0, "c2": c2, "la": la, "lb": lb, "alpha_deg": alpha}
        nodes_r = [f"n{n}" for n in (n1, cg, n2) if n]
        d: dict[str, Any] = {"name": f"e{r}", "type": typ, "nodes": nodes_r}
        cls = ELEMENT_TYPES.get((typ, len(nodes_r)))
        if cls is not None:  # otherwise model_from_dict names the type and the node counts that exist
            d.update({name: columns[col] for name, col in cls.SOURCE_FIELDS.items()})
        elements.append(d)

    nb = data.get("nb_node")
    if not nb:
        raise ModelError(f"{src}: nb_node (the number of nodes) is required")
    nb = whole("top level", "nb_node", nb)
    if not 1 <= nb <= MAX_NODES:
        raise ModelError(f"{src}: nb_node = {nb} nodes; at most {MAX_NODES} (MAX_NODES), at least 1")
    nodes = [f"n{i}" for i in range(1, nb + 1)]

    def dof(where: str, v: Any) -> str:
        d = whole(where, "dof", v)
        if d not in _DOF:
            raise ModelError(f"{src}: {where}: dof {d}; valid: 1 (x), 2 (y), 3 (theta)")
        return _DOF[d]

    fix = []
    for i, (n, dd, val) in enumerate(rows("fix", 3, "[node, dof, value]")):
        where = f"fix row {i + 1}"
        cd = dof(where, dd)
        value = number(where, "value", val)
        fix.append({"node": node(where, n), "coord": cd, **({"value_deg": value} if cd == "theta" else {"value": value})})
    fixin: dict[str, dict] = {}
    for i, row in enumerate(rows("fixin")):
        where = f"fixin row {i + 1}"
        if len(row) < 2:
            raise ModelError(f"{src}: {where}: has {len(row)} columns; the layout has [node, dof, ...]")
        nm = f"fixin{whole(where, 'node', row[0])}"
        block = fixin.setdefault(nm, {"name": nm, "node": node(where, row[0]), "coords": []})
        block["coords"].append(dof(where, row[1]))

    def lin_terms(where: str, row: list) -> tuple[list[dict], bool]:
        terms = []
        for base in (0, 4):
            n = whole(where, f"column {base + 1}", row[base])
            for j, cd in enumerate(("x", "y", "theta")):
                coef = number(where, f"column {base + 2 + j}", row[base + 1 + j])
                if n and coef:
                    terms.append({"node": f"n{n}", "coord": cd, "coeff": coef})
        only_angles = all(t["coord"] == "theta" for t in terms)
        return terms, only_angles

    cons = []
    for i, row in enumerate(rows("con_perm", 9, "[n cx cy cθ | m cx cy cθ | offset]")):
        where = f"con_perm row {i + 1}"
        terms, ang = lin_terms(where, row)
        cons.append({"name": f"con_perm{i + 1}", "terms": terms,
                     ("offset_deg" if ang else "offset"): number(where, "offset", row[8])})
    uni = []
    for i, row in enumerate(rows("con_temp", 11, "[n cx cy cθ | m cx cy cθ | offset C K]")):
        where = f"con_temp row {i + 1}"
        terms, ang = lin_terms(where, row)
        uni.append({"name": f"con_temp{i + 1}", "terms": terms,
                    ("offset_deg" if ang else "offset"): number(where, "offset", row[8]),
                    "C": number(where, "C", row[9]), "K": number(where, "K", row[10]), "method": "penalty",
                    "violated_when": "negative"})
    acts = []
    for i, (n, dd, val) in enumerate(rows("force_nc", 3, "[node, dof, value]")):
        where = f"force_nc row {i + 1}"
        cd = dof(where, dd)
        acts.append({"name": f"force_nc{i + 1}", "kind": "torque" if cd == "theta" else "force",
                     "node": node(where, n), "coord": cd, "value": number(where, "value", val)})
    ref = data.get("ref")
    if not isinstance(ref, list) or len(ref) != 4:
        raise ModelError(f"{src}: ref must be [node, x, y, theta_deg], got {short_repr(ref)}")
    chain = []
    for i, row in enumerate(rows("position", 4, "[elem_row, from_node, second_node, angle_deg]")):
        where = f"position row {i + 1}"
        er = whole(where, "elem_row", row[0])
        if not 1 <= er <= len(elements):
            raise ModelError(f"{src}: {where}: element row {er}; elem has {len(elements)} rows")
        st = {"element": f"e{er}", "from": node(where, row[1]), "angle_deg": number(where, "angle_deg", row[3])}
        if whole(where, "second_node", row[2]):
            st["to"] = node(where, row[2])
        chain.append(st)
    named = {
        "name": data.get("name") or Path(source).stem, "description": data.get("description", ""),
        "gravity": data.get("gravity", 9.81), "slope_deg": number("top level", "slope", data.get("slope", 0.0)),
        "elements": elements, "fix": fix, "fixin": list(fixin.values()), "constraints": cons,
        "unilateral": uni, "actuators": acts,
        "placing": {"ref": {"node": node("ref", ref[0]), "x": ref[1], "y": ref[2], "theta_deg": ref[3]},
                    "chain": chain},
    }
    named["nodes"] = nodes
    return model_from_dict(named, source=source)
