"""The FMI 3.0 form of an elgen FMU's variables and its modelDescription.xml / sources/buildDescription.xml.

FMI 3.0 has array variables: the scalars of the FMI 2.0 layout that share a name and differ in their indices
(``q[1,1]`` ... ``q[5,2]``, ``beta1[1]`` ... ``beta1[5]``, ``K[3,1,2]``) become one array variable (``q`` with
dimensions 5 x 2), its elements in row-major order (the last index fastest), each mapped to the FMI 2.0 value
reference the FMU's C layer stores it under (``Fmi3Layout.c_tables``). Value reference 0 is ``time``.
"""
from __future__ import annotations

import itertools
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

from .._version import __version__
from .description import SEMANTICS, UNITY_SOURCE
from .variables import FmuLayout

TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
_TYPE_CODE = {"time": 0, "Float64": 1, "Int32": 2, "Boolean": 3}
_INDEXED = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\[([0-9, ]+)\]$")


@dataclass
class Var3:
    name: str
    type: str                       # Float64 | Int32 | Boolean | time
    causality: str
    variability: str
    vr: int
    description: str = ""
    initial: str | None = None
    dims: tuple[int, ...] = ()
    elements: list[int] = field(default_factory=list)     # FMI 2.0 value references, row-major
    starts: list | None = None


@dataclass
class Fmi3Layout:
    kind: str
    variables: list[Var3]

    @classmethod
    def of(cls, lay: FmuLayout) -> "Fmi3Layout":
        if lay.interface != "cs":
            raise ValueError("the FMI 3.0 form is built for Co-Simulation FMUs")
        groups: dict[tuple, list] = {}
        order: list[tuple] = []
        for v in lay.variables:
            m = _INDEXED.match(v.name)
            base, idx = (m.group(1), tuple(int(i) for i in m.group(2).split(","))) if m else (v.name, ())
            key = (base, v.type)
            if key not in groups:
                groups[key] = []
                order.append(key)
            groups[key].append((idx, v))
        out = [Var3("time", "time", "independent", "continuous", 0, "simulation time")]
        for base, type_ in order:
            items = groups[base, type_]
            first = items[0][1]
            if any((v.causality, v.variability, v.initial) != (first.causality, first.variability, first.initial)
                   for _, v in items):
                raise ValueError(f"the elements of {base} differ in causality, variability or initial")
            grid = _grid(items)
            if grid is not None:
                out.append(_var(base, type_, first, *grid, len(out)))
                continue
            # a quantity only some followers have, or with a size per follower (a mixed fleet's model parameters,
            # its Θ̂_i(0)): one variable per follower, <name>_f<i>
            for i in sorted({idx[0] for idx, _ in items if idx}):
                sub = [(idx[1:], v) for idx, v in items if idx and idx[0] == i]
                g = _grid(sub)
                if g is None:
                    raise ValueError(f"the elements of {base} of follower {i} do not fill an array")
                out.append(_var(f"{base}_f{i}", type_, sub[0][1], *g, len(out)))
        return cls(lay.kind, out)

    def c_tables(self) -> list[str]:
        """elgen_fmu_config.h's FMI 3.0 tables: per FMI 3.0 value reference its type, element count, first element
        and name; the elements' FMI 2.0 value references."""
        first, at = [], 0
        for v in self.variables:
            first.append(at)
            at += len(v.elements)
        elements = [e for v in self.variables for e in v.elements]
        nv = len(self.variables)
        esc = lambda t: '"' + t.replace("\\", "\\\\").replace('"', '\\"') + '"'
        return [
            f"#define ELGEN_FMU3_NV {nv}",
            f"static const int elgen_fmu3_type[{nv}] = {{{', '.join(str(_TYPE_CODE[v.type]) for v in self.variables)}}};",
            f"static const int elgen_fmu3_count[{nv}] = {{{', '.join(str(len(v.elements)) for v in self.variables)}}};",
            f"static const int elgen_fmu3_first[{nv}] = {{{', '.join(map(str, first))}}};",
            f"static const int elgen_fmu3_element[{max(len(elements), 1)}] = {{{', '.join(map(str, elements)) or '0'}}};",
            f"static const char* const elgen_fmu3_name[{nv}] = {{{', '.join(esc(v.name) for v in self.variables)}}};",
        ]


def _grid(items):
    """(dims, elements row-major) when the indices of ``items`` fill an array (or it is one scalar), else None."""
    rank = {len(i) for i, _ in items}
    if len(rank) != 1:
        return None
    r = rank.pop()
    dims = tuple(max(i[d] for i, _ in items) for d in range(r))
    by_index = {i: v for i, v in items}
    cells = list(itertools.product(*(range(1, d + 1) for d in dims)))
    if len(by_index) != len(items) or set(by_index) != set(cells):
        return None
    return dims, [by_index[i] for i in cells]


def _var(name, type_, first, dims, elems, vr) -> Var3:
    starts = None if first.start is None else [e.start for e in elems]
    return Var3(name, TYPES[type_], first.causality, first.variability, vr, _base_text(first), first.initial, dims,
                [e.vr for e in elems], starts)


def _base_text(v) -> str:
    """An element's description without what names the element (its follower, coordinate or entry)."""
    text = v.description
    for cut in (", follower ", ", coordinate ", ", entry "):
        k = text.find(cut)
        if k >= 0:
            text = text[:k]
    return text


def _start_text(v: Var3) -> str:
    return " ".join(repr(float(x)) if v.type == "Float64" else str(int(x)) for x in v.starts)


def model_description3(lay3: Fmi3Layout, *, model_name: str, model_identifier: str, token: str, description: str,
                       step: float, stop: float | None) -> str:
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": model_name, "instantiationToken": token,
        "description": f"{description} {SEMANTICS[lay3.kind]}".strip(),
        "generationTool": f"elgen {__version__}", "variableNamingConvention": "structured"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model_identifier, "canHandleVariableCommunicationStepSize": "true",
        "canGetAndSetFMUState": "true", "canSerializeFMUState": "true", "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "hasEventMode": "false", "maxOutputDerivativeOrder": "0", "providesIntermediateUpdate": "false",
        "mightReturnEarlyFromDoStep": "false", "canReturnEarlyAfterIntermediateUpdate": "false"})
    cats = ET.SubElement(root, "LogCategories")
    for name, what in (("logEvents", "events of the followers"), ("logStatusError", "errors"),
                       ("logAll", "everything")):
        ET.SubElement(cats, "Category", {"name": name, "description": what})
    exp = {"startTime": "0.0", "stepSize": repr(float(step))}
    if stop is not None:
        exp["stopTime"] = repr(float(stop))
    ET.SubElement(root, "DefaultExperiment", exp)
    mv = ET.SubElement(root, "ModelVariables")
    for v in lay3.variables:
        attrs = {"name": v.name, "valueReference": str(v.vr), "causality": v.causality, "variability": v.variability}
        if v.description:
            attrs["description"] = v.description
        if v.initial is not None:
            attrs["initial"] = v.initial
        if v.starts is not None:
            attrs["start"] = _start_text(v)
        el = ET.SubElement(mv, "Float64" if v.type == "time" else v.type, attrs)
        for d in v.dims:
            ET.SubElement(el, "Dimension", {"start": str(d)})
    ms = ET.SubElement(root, "ModelStructure")
    inputs = " ".join(str(v.vr) for v in lay3.variables if v.causality == "input")
    outs = [v for v in lay3.variables if v.causality == "output"]
    for v in outs:
        ET.SubElement(ms, "Output", {"valueReference": str(v.vr), "dependencies": inputs})   # direct feedthrough
    for v in outs:
        ET.SubElement(ms, "InitialUnknown", {"valueReference": str(v.vr)})
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def build_description(model_identifier: str) -> str:
    """sources/buildDescription.xml: the one unity file that builds the FMU."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    cfg = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": model_identifier})
    files = ET.SubElement(cfg, "SourceFileSet", {"language": "C99"})
    ET.SubElement(files, "SourceFile", {"name": UNITY_SOURCE})
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
