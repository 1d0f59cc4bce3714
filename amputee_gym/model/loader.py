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
from .model import Model, ModelError, PlaceStep, Placing
from .walker import WALKER_FIELDS, Walker, default_hip_node, make_leg

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"

_ANGLE_KEYS = {"alpha_deg": "alpha"}


def shipped_models() -> dict[str, Path]:
    """Model name -> path of the model files shipped in ``amputee_gym/models/`` (package data)."""
    return {p.stem: p for p in sorted(MODELS_DIR.glob("*.yaml"))}


def resolve_model_path(name_or_path: str | Path) -> Path:
    """A shipped model name or a path to a model file."""
    if not isinstance(name_or_path, (str, Path)) or not str(name_or_path) or "\0" in str(name_or_path):
        raise ModelError(f"model {name_or_path!r}: give a shipped model's name or the path of a .yaml model file")
    p = Path(name_or_path)
    models = shipped_models()
    if str(name_or_path) in models and p.suffix == "":
        return models[str(name_or_path)]
    if p.exists() or p.is_symlink():
        if p.suffix not in (".yaml", ".yml"):
            raise ModelError(f"{p}: is not a model file: model files end in .yaml or .yml")
        return p
    raise ModelError(
        f"model {str(name_or_path)!r}: no such file, and not a shipped model; shipped models are {sorted(models)}"
    )


#: the largest model file read [bytes]
MAX_MODEL_FILE_BYTES = 1 << 20
#: the most YAML nodes a model file may expand to, aliases followed
MAX_YAML_NODES = 100_000


class _ModelYamlLoader(yaml.SafeLoader):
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
                    None, None, f"key {key!r} appears twice in one mapping (first on line {seen[key] + 1})",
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


def read_model_file(path: Path) -> Any:
    """The parsed YAML of a model file, within the limits: a regular file of at most
    :data:`MAX_MODEL_FILE_BYTES`, UTF-8 text, no repeated key, at most
    :data:`MAX_YAML_NODES` nodes with aliases expanded."""
    try:
        st = path.stat()
    except OSError as exc:
        raise ModelError(f"{path}: cannot be read ({exc.strerror})") from None
    import stat as stat_mod

    if not stat_mod.S_ISREG(st.st_mode):
        raise ModelError(f"{path}: is not a regular file (a directory or a device); give a model file")
    if st.st_size > MAX_MODEL_FILE_BYTES:
        raise ModelError(f"{path}: is {st.st_size} bytes; a model file has at most {MAX_MODEL_FILE_BYTES} bytes")
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_MODEL_FILE_BYTES + 1)
    except OSError as exc:
        raise ModelError(f"{path}: cannot be read ({exc.strerror})") from None
    if len(raw) > MAX_MODEL_FILE_BYTES:
        raise ModelError(f"{path}: is larger than {MAX_MODEL_FILE_BYTES} bytes, the most a model file may have")
    if b"\0" in raw:
        raise ModelError(f"{path}: holds NUL bytes: not a text file; give a YAML model file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"{path}: is not UTF-8 text (byte {exc.start}); give a YAML model file") from None
    loader = _ModelYamlLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        if _expanded_size(node, {}, MAX_YAML_NODES) > MAX_YAML_NODES:
            raise ModelError(f"{path}: expands to more than {MAX_YAML_NODES} YAML nodes with its aliases followed "
                             "(an alias bomb?); a model file needs far fewer")
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise ModelError(f"{path}: not valid YAML: {yaml_problem(exc)}") from None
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
        raise ModelError(f"{src}: {where}: {key} must be a name (a string), got {v!r}")
    return v


# ------------------------------------------------------------------------------------
# named format
# ------------------------------------------------------------------------------------
_TOP_KEYS = {
    "name", "description", "references", "format", "gravity", "slope_deg", "slope_rad", "nodes", "elements",
    "fix", "fixin", "feet", "constraints", "unilateral", "actuators", "placing", "initial_fixin", "initial_active", "walker", "contact",
}


def _num(src: str, where: str, key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ModelError(f"{src}: {where}: {key} = {v!r} must be a finite number")
    if key.endswith("_deg") and abs(v) > 360.0:
        raise ModelError(f"{src}: {where}: {key} = {v} is out of range; angles in degrees lie in [-360, 360]")
    return float(v)


def _mapping(src: str, where: str, v: Any) -> dict:
    if not isinstance(v, dict):
        raise ModelError(f"{src}: {where}: expected a mapping of fields, got {v!r}")
    return v


def _list(src: str, where: str, v: Any) -> list:
    if v is None:
        return []
    if not isinstance(v, list):
        raise ModelError(f"{src}: {where}: expected a list, got {v!r}")
    return v


def _element(src: str, i: int, d: Any) -> Element:
    d = dict(_mapping(src, f"elements[{i}]", d))
    name = d.pop("name", None)
    if not isinstance(name, str) or not name:
        raise ModelError(f"{src}: elements[{i}]: needs a 'name' (a non-empty string)")
    where = f"element {name!r}"
    typ = d.pop("type", None)
    nodes = d.pop("nodes", None)
    if not isinstance(nodes, list) or not all(isinstance(n, str) for n in nodes):
        raise ModelError(f"{src}: {where}: 'nodes' must be a list of node names")
    if not isinstance(typ, str) or typ not in {t for t, _ in ELEMENT_TYPES}:
        raise ModelError(f"{src}: {where}: unknown element type {typ!r}; valid: {', '.join(element_types())}")
    cls = ELEMENT_TYPES.get((typ, len(nodes)))
    if cls is None:
        valid = sorted({f"{t} with {n} node(s)" for t, n in ELEMENT_TYPES})
        raise ModelError(f"{src}: {where}: type {typ!r} with {len(nodes)} node(s) is not an element; valid: {valid}")
    kwargs: dict[str, float] = {}
    for k, v in d.items():
        key = _ANGLE_KEYS.get(k, k)
        if key not in cls.PARAMS:
            valid = sorted(set(cls.PARAMS) - {"alpha"} | ({"alpha_deg"} if "alpha" in cls.PARAMS else set()))
            raise ModelError(f"{src}: {where}: unknown field {k!r} for type {typ}; valid: {valid}")
        val = _num(src, where, k, v)
        kwargs[key] = math.radians(val) if k.endswith("_deg") else val
    return cls(name=name, nodes=tuple(nodes), **kwargs)


def _terms(src: str, where: str, raw: Any) -> list[tuple[str, str, float]]:
    out = []
    for j, t in enumerate(_list(src, where, raw)):
        t = _mapping(src, f"{where}.terms[{j}]", t)
        extra = set(t) - {"node", "coord", "coeff"}
        if extra:
            raise ModelError(f"{src}: {where}.terms[{j}]: unknown field(s) {sorted(extra)}; valid: node, coord, coeff")
        out.append((t.get("node"), t.get("coord"), _num(src, where, "coeff", t.get("coeff", 1.0))))
    return out


def _offset(src: str, where: str, d: dict) -> float:
    if "offset_deg" in d and "offset" in d:
        raise ModelError(f"{src}: {where}: give 'offset' (SI) or 'offset_deg', not both")
    if "offset_deg" in d:
        return math.radians(_num(src, where, "offset_deg", d["offset_deg"]))
    return _num(src, where, "offset", d.get("offset", 0.0))


def _check_keys(src: str, where: str, d: dict, valid: set[str]) -> None:
    extra = set(d) - valid
    if extra:
        raise ModelError(f"{src}: {where}: unknown field(s) {sorted(extra)}; valid: {sorted(valid)}")


def _walker(src: str, raw: Any, feet: Any, elements: list[Element], actuators: list[Actuator]) -> Walker | None:
    """The ``walker:`` section as a :class:`Walker` (None when the file has none).

    Legs are keyed by their foot's name; a foot's ``leg:`` field is its leg's label
    (the foot's name when absent). Without ``hip_node`` the hip is
    :func:`~.walker.default_hip_node`; without ``torque_actuators``, every torque
    actuator in the file's order. The model's validation checks the rest."""
    labels = {}
    for i, p in enumerate(_list(src, "feet", feet)):
        if "leg" in p:
            if not isinstance(p["leg"], str) or not p["leg"]:
                raise ModelError(f"{src}: feet[{i}]: leg = {p['leg']!r} must be a name (the leg's label)")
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
                         f"thigh to foot, got {legs_raw!r}")
    legs = []
    for foot, segs in legs_raw.items():
        if not isinstance(segs, list) or not all(isinstance(x, str) for x in segs):
            raise ModelError(f"{src}: walker.legs.{foot}: expected a list of element names from thigh to foot, "
                             f"got {segs!r}")
        legs.append(make_leg(labels.get(foot, str(foot)), str(foot), segs, elements))
    for foot, label in labels.items():
        if foot not in legs_raw:
            raise ModelError(f"{src}: feet: foot {foot!r} gives the leg label {label!r}, but walker.legs lists no "
                             f"leg for it; legs are listed for {sorted(map(str, legs_raw))}")
    hip = w.get("hip_node", default_hip_node(elements))
    torques = w.get("torque_actuators", [a.name for a in actuators if a.kind == "torque"])
    if not isinstance(torques, list) or not all(isinstance(x, str) for x in torques):
        raise ModelError(f"{src}: walker.torque_actuators: expected a list of actuator names, got {torques!r}")
    length = w["leg_length_m"]
    return Walker(legs=tuple(legs), hip_node=hip, symmetric=w.get("symmetric", False),
                  leg_length_m=float(length) if isinstance(length, int) and not isinstance(length, bool) else length,
                  torque_actuators=tuple(torques), body_mass_kg=w.get("body_mass_kg"), height_m=w.get("height_m"))


def model_from_dict(data: dict, source: str = "<memory>") -> Model:
    """Build a validated :class:`Model` from the named format (a parsed YAML mapping)."""
    src = source
    if "meta" in data:
        raise ModelError(f"{src}: top level: unknown field 'meta'; the walker's description (legs, leg_length_m, "
                         f"symmetric, ...) is the 'walker:' section, with fields {list(WALKER_FIELDS)}")
    _check_keys(src, "top level", data, _TOP_KEYS)
    name = data.get("name") or Path(source).stem
    if not isinstance(name, str):
        raise ModelError(f"{src}: name must be a string, got {name!r}")
    elements = [_element(src, i, d) for i, d in enumerate(_list(src, "elements", data.get("elements")))]
    if not elements:
        raise ModelError(f"{src}: 'elements' must list at least one element")
    nodes = data.get("nodes")
    if nodes is None:
        # required, so that a misspelt node name is an error rather than a new node
        raise ModelError(f"{src}: 'nodes' must list every node name (each element's nodes refer to it)")
    nodes = _list(src, "nodes", nodes)
    if not all(isinstance(n, str) for n in nodes):
        raise ModelError(f"{src}: nodes must be a list of names (strings), got {nodes!r}")

    fixes = []
    for i, f in enumerate(_list(src, "fix", data.get("fix"))):
        f = _mapping(src, f"fix[{i}]", f)
        _check_keys(src, f"fix[{i}]", f, {"node", "coord", "value", "value_deg"})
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
            if not isinstance(coords, list) or not all(isinstance(c, str) for c in coords):
                raise ModelError(f"{src}: {group}[{i}]: coords must be a list of x, y, theta")
            coords = tuple(coords)
            pins.append(Pin(name=p["name"], node=p.get("node"), coords=coords, is_foot=is_foot))

    lin = []
    for i, c in enumerate(_list(src, "constraints", data.get("constraints"))):
        c = _mapping(src, f"constraints[{i}]", c)
        _check_keys(src, f"constraints[{i}]", c, {"name", "terms", "offset", "offset_deg"})
        nm = c.get("name", f"constraint{i}")
        lin.append(LinearConstraint(name=nm, terms=_terms(src, f"constraint {nm!r}", c.get("terms")),
                                    offset=_offset(src, f"constraint {nm!r}", c)))

    uni = []
    for i, u in enumerate(_list(src, "unilateral", data.get("unilateral"))):
        u = _mapping(src, f"unilateral[{i}]", u)
        _check_keys(src, f"unilateral[{i}]", u,
                    {"name", "terms", "offset", "offset_deg", "violated_when", "method", "K", "C", "release_with"})
        nm = u.get("name", f"unilateral{i}")
        w = f"unilateral {nm!r}"
        uni.append(UnilateralConstraint(
            name=nm, terms=_terms(src, w, u.get("terms")), offset=_offset(src, w, u),
            violated_when=u.get("violated_when", "negative"), method=u.get("method", "penalty"),
            K=_num(src, w, "K", u.get("K", 1000.0)), C=_num(src, w, "C", u.get("C", 1000.0)),
            release_with=u.get("release_with")))

    acts = []
    for i, a in enumerate(_list(src, "actuators", data.get("actuators"))):
        a = _mapping(src, f"actuators[{i}]", a)
        _check_keys(src, f"actuators[{i}]", a, {"name", "kind", "node", "reaction", "coord", "value", "limit"})
        if not isinstance(a.get("name"), str):
            raise ModelError(f"{src}: actuators[{i}]: needs a 'name' (a string)")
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
    rates = {k: _num(src, "placing.rates", k, v) for k, v in (pl.get("rates") or {}).items()}
    vels = {}
    for k, v in (pl.get("velocities") or {}).items():
        if not (isinstance(v, list) and len(v) == 2):
            raise ModelError(f"{src}: placing.velocities.{k}: expected [vx, vy] in m/s, got {v!r}")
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
            raise ModelError(f"{src}: {key} must be a name or a list of names, got {v!r}")
        initial += v
    return Model(
        name=name, nodes=nodes, elements=elements, placing=placing, fixes=fixes, pins=pins,
        linear_constraints=lin, unilateral=uni, actuators=acts, slope=slope,
        gravity=_num(src, "top level", "gravity", data.get("gravity", 9.81)),
        description=str(data.get("description", "")).strip(), initial_pins=list(initial),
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

    def rows(key: str) -> list[list[float]]:
        v = data.get(key) or []
        if v and not isinstance(v[0], list):
            v = [v]
        return v

    def node(n: Any) -> str:
        return f"n{int(n)}"

    def mat_row(i: int) -> list[float]:
        m = rows("mat")
        if not i:
            return [0.0] * 6
        if not 1 <= i <= len(m):
            raise ModelError(f"{src}: elem refers to mat row {i}; mat has {len(m)} rows")
        return (list(m[i - 1]) + [0.0] * 6)[:6]

    def lon_row(i: int) -> list[float]:
        m = rows("lon")
        if not i:
            return [0.0, 0.0]
        if not 1 <= i <= len(m):
            raise ModelError(f"{src}: elem refers to lon row {i}; lon has {len(m)} rows")
        return (list(m[i - 1]) + [0.0, 0.0])[:2]

    codes = source_type_codes()
    letters = element_types()
    elements: list[dict] = []
    for r, row in enumerate(rows("elem"), start=1):
        if len(row) != 7:
            raise ModelError(f"{src}: elem row {r}: has {len(row)} columns; the layout has 7 [type, mat, lon, cg, n1, n2, atta]")
        typ = codes.get(row[0], row[0]) if not isinstance(row[0], str) else row[0]
        if typ not in letters:
            raise ModelError(f"{src}: elem row {r}: type {row[0]!r}; valid: letters {' '.join(letters)} "
                             f"or codes {_code_range(sorted(codes))}")
        m, J, c, k, L0, c2 = mat_row(int(row[1]))
        la, lb = lon_row(int(row[2]))
        cg, n1, n2 = int(row[3]), int(row[4]), int(row[5])
        alpha = float(rows("atta")[int(row[6]) - 1][0]) if int(row[6]) else 0.0
        columns = {"m": m, "J": J, "c": c, "k": k, "L0": L0, "c2": c2, "la": la, "lb": lb, "alpha_deg": alpha}
        nodes_r = [node(n) for n in (n1, cg, n2) if n]
        d: dict[str, Any] = {"name": f"e{r}", "type": typ, "nodes": nodes_r}
        cls = ELEMENT_TYPES.get((typ, len(nodes_r)))
        if cls is not None:  # otherwise model_from_dict names the type and the node counts that exist
            d.update({name: columns[col] for name, col in cls.SOURCE_FIELDS.items()})
        elements.append(d)

    nb = data.get("nb_node")
    if not nb:
        raise ModelError(f"{src}: nb_node (the number of nodes) is required")
    nodes = [node(i) for i in range(1, int(nb) + 1)]

    def dof(where: str, v: Any) -> str:
        if int(v) not in _DOF:
            raise ModelError(f"{src}: {where}: dof {v!r}; valid: 1 (x), 2 (y), 3 (theta)")
        return _DOF[int(v)]

    fix = []
    for i, (n, dd, val) in enumerate(rows("fix")):
        cd = dof(f"fix row {i + 1}", dd)
        fix.append({"node": node(n), "coord": cd, **({"value_deg": val} if cd == "theta" else {"value": val})})
    fixin: dict[str, dict] = {}
    for i, row in enumerate(rows("fixin")):
        nm = f"fixin{int(row[0])}"
        fixin.setdefault(nm, {"name": nm, "node": node(row[0]), "coords": []})["coords"].append(dof(f"fixin row {i + 1}", row[1]))

    def lin_terms(where: str, row: list[float]) -> tuple[list[dict], bool]:
        terms = []
        for base in (0, 4):
            n = int(row[base])
            for j, cd in enumerate(("x", "y", "theta")):
                if n and row[base + 1 + j]:
                    terms.append({"node": node(n), "coord": cd, "coeff": float(row[base + 1 + j])})
        only_angles = all(t["coord"] == "theta" for t in terms)
        return terms, only_angles

    cons = []
    for i, row in enumerate(rows("con_perm")):
        terms, ang = lin_terms(f"con_perm row {i + 1}", row)
        cons.append({"name": f"con_perm{i + 1}", "terms": terms, ("offset_deg" if ang else "offset"): float(row[8])})
    uni = []
    for i, row in enumerate(rows("con_temp")):
        if len(row) != 11:
            raise ModelError(f"{src}: con_temp row {i + 1}: has {len(row)} columns; the layout has 11 "
                             "[n cx cy cθ | m cx cy cθ | offset C K]")
        terms, ang = lin_terms(f"con_temp row {i + 1}", row)
        uni.append({"name": f"con_temp{i + 1}", "terms": terms, ("offset_deg" if ang else "offset"): float(row[8]),
                    "C": float(row[9]), "K": float(row[10]), "method": "penalty", "violated_when": "negative"})
    acts = []
    for i, (n, dd, val) in enumerate(rows("force_nc")):
        cd = dof(f"force_nc row {i + 1}", dd)
        acts.append({"name": f"force_nc{i + 1}", "kind": "torque" if cd == "theta" else "force",
                     "node": node(n), "coord": cd, "value": float(val)})
    ref = data.get("ref")
    if not ref or len(ref) != 4:
        raise ModelError(f"{src}: ref must be [node, x, y, theta_deg], got {ref!r}")
    chain = []
    for i, row in enumerate(rows("position")):
        if len(row) != 4:
            raise ModelError(f"{src}: position row {i + 1}: expected [elem_row, from_node, second_node, angle_deg]")
        er = int(row[0])
        if not 1 <= er <= len(elements):
            raise ModelError(f"{src}: position row {i + 1}: element row {er}; elem has {len(elements)} rows")
        st = {"element": f"e{er}", "from": node(row[1]), "angle_deg": float(row[3])}
        if int(row[2]):
            st["to"] = node(row[2])
        chain.append(st)
    named = {
        "name": data.get("name") or Path(source).stem, "description": data.get("description", ""),
        "gravity": data.get("gravity", 9.81), "slope_deg": float(data.get("slope", 0.0)),
        "elements": elements, "fix": fix, "fixin": list(fixin.values()), "constraints": cons,
        "unilateral": uni, "actuators": acts,
        "placing": {"ref": {"node": node(ref[0]), "x": ref[1], "y": ref[2], "theta_deg": ref[3]}, "chain": chain},
    }
    named["nodes"] = nodes
    return model_from_dict(named, source=source)
