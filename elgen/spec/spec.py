"""The validated spec: one object with the agent model, the network, the controller, trigger,
initial conditions and simulation settings. ``load_spec`` is the only way in."""
from __future__ import annotations

import copy
import hashlib
import json
from functools import cached_property
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from ..errors import SpecError
from ..network import Network
from .groups import FollowerGroup, parse_groups, resolve_group_includes, structure_key
from .loader import Sources, apply_overrides, normalise_overrides, read_toml, resolve_agent_include
from .schema import (AgentSpec, ControllerSpec, DesignOptions, InitialSpec, SimulationSpec, TriggerSpec, parse_agent,
                     parse_controller, parse_design, parse_initial, parse_link, parse_network, parse_sensing,
                     parse_simulation, parse_trigger, spd_blocks)
from .table import Table, check_matrix, check_vector
from .urdf_agent import UrdfAgentSpec, is_urdf_agent, parse_urdf_agent

_MODEL_CACHE: dict = {}
_MODEL_CACHE_SIZE = 16

TOP_LEVEL = ("name", "description", "agent", "followers", "network", "controller", "trigger", "initial", "simulation",
             "design", "sensing")


class Spec:
    """A validated spec. ``data`` is the merged raw content (includes inlined, overrides applied)."""

    def __init__(self, data: dict, *, path: Path | None, sources: Sources, agent_dir: Path,
                 group_dirs: list[Path] | None = None):
        self.data = data
        self.path = path
        self.sources = sources
        self.agent_dir = agent_dir
        self.group_dirs = list(group_dirs or [])
        self._validate()

    # -- validation ----------------------------------------------------------------------------
    def _validate(self) -> None:
        top = Table(self.data, "", self.sources)
        stem = self.path.stem if self.path else "spec"
        self.name = top.string("name", stem)
        self.description = top.string("description", "")
        nt = top.sub("network", required=True)
        self.network: Network = parse_network(nt)
        self.link = parse_link(nt.sub("link")) if "link" in nt.data else None
        n = self.network.n
        if top.has("agent") and top.has("followers"):
            raise self.sources.error("followers", "give either 'agent' (every follower the same model) or "
                                                  "[[followers]] groups, not both")
        if top.has("followers"):
            self.groups: tuple[FollowerGroup, ...] = parse_groups(top, n, self.group_dirs)
        else:
            agent_table = top.sub("agent", required=True)
            parse = parse_urdf_agent if is_urdf_agent(agent_table) else parse_agent
            a = parse(agent_table, n, self.agent_dir)
            self.groups = (FollowerGroup(index=1, key="agent", agent_spec=a, agent_dir=self.agent_dir, first=0,
                                         count=n, structure=structure_key(self.data.get("agent"), a)),)
        p = self.groups[0].agent_spec.dof

        ct = top.sub("controller")
        self.controller: ControllerSpec | None = parse_controller(ct, n, p) if ct is not None else None
        tt = top.sub("trigger")
        if tt is not None and self.controller is None:
            raise self.sources.error("trigger", "a [trigger] needs a [controller] (its keys depend on the controller)")
        self.trigger: TriggerSpec | None = (parse_trigger(tt, self.controller.kind, n, p) if tt is not None else None)
        it = top.sub("initial")
        self.initial: InitialSpec | None = parse_initial(it, n, p) if it is not None else None
        self.simulation: SimulationSpec = parse_simulation(top.sub("simulation"))
        self.design_options: DesignOptions = parse_design(top.sub("design"), p)
        self.sensing = parse_sensing(top.sub("sensing"), p, self.simulation.method)
        top.finish()
        if self.simulation.saturate and self.tau_max is None:
            missing = next(g for g in self.groups if g.agent_spec.tau_max is None)
            raise self.sources.error("simulation.saturate", "saturation needs the torque budget: give tau_max (a "
                                     f"number or one per joint) in the agent table of {missing.describe()}")

        if self.controller is not None and self.controller.kind == "variable_gain":
            from ..network import GraphError
            try:
                self.network.require_undirected_followers()
            except GraphError as exc:
                raise self.sources.error("network", f"{exc} (controller.kind = 'variable_gain')") from None

    # -- derived objects -----------------------------------------------------------------------
    @cached_property
    def tau_max(self) -> np.ndarray | None:
        """(n, p) torque budget of every follower (its agent's tau_max), None unless every group gives one."""
        rows = []
        for g in self.groups:
            tm = getattr(g.agent_spec, "tau_max", None)
            if tm is None:
                return None
            rows.append(np.tile(np.asarray(tm, float), (g.count, 1)))
        return np.vstack(rows)

    # -- follower groups -------------------------------------------------------------------------
    @property
    def mixed(self) -> bool:
        """Followers of more than one model structure (a heterogeneous fleet)."""
        return len({g.structure for g in self.groups}) > 1

    @cached_property
    def structures(self) -> tuple[tuple[FollowerGroup, ...], ...]:
        """The groups by structure, in order of first appearance (groups of one structure share code)."""
        out: dict[str, list[FollowerGroup]] = {}
        for g in self.groups:
            out.setdefault(g.structure, []).append(g)
        return tuple(tuple(v) for v in out.values())

    @cached_property
    def group_of(self) -> np.ndarray:
        """(n,) 0-based group index of each follower."""
        return np.concatenate([np.full(g.count, g.index - 1) for g in self.groups]).astype(np.int64)

    @cached_property
    def structure_of(self) -> np.ndarray:
        """(n,) 0-based structure index of each follower (the order of ``structures``)."""
        index = {grp[0].structure: k for k, grp in enumerate(self.structures)}
        return np.array([index[self.groups[g].structure] for g in self.group_of], dtype=np.int64)

    def _single(self, what: str):
        if self.mixed:
            names = ", ".join(g.describe() for g in self.groups)
            raise self.sources.error("followers", f"{what} needs one agent model, but this spec's followers have "
                                                  f"models of different structure: {names}")

    @property
    def agent_spec(self):
        """The agent definition (one structure; the first group's, with every follower's parameters)."""
        self._single("this part of elgen")
        if len(self.groups) == 1:
            return self.groups[0].agent_spec
        import dataclasses
        rows = np.vstack([g.agent_spec.parameter_table for g in self.groups])
        return dataclasses.replace(self.groups[0].agent_spec, parameter_table=rows)

    @cached_property
    def agent(self):
        """The AgentModel (CasADi SX, NumPy evaluation helpers), built on first use; for groups that share
        one structure, the first group's model with every follower's parameter row.

        Models are cached per process by their agent definition, so the many specs of a sweep that
        differ only in gains or initial conditions share one model."""
        self._single("this part of elgen")
        if len(self.groups) == 1:
            return self.group_model(self.groups[0])
        model = copy.copy(self.group_model(self.groups[0]))
        model.param_table = np.vstack([self.group_model(g).param_table for g in self.groups])
        return model

    def follower_model(self, i: int):
        """(AgentModel, parameter row) of follower i (0-based), from its group."""
        g = self.groups[int(self.group_of[i])]
        m = self.group_model(g)
        return m, m.param_table[i - g.first]

    def group_model(self, group: FollowerGroup):
        """The AgentModel of one group (its parameter table has one row per follower of the group)."""
        from ..model import build_agent
        definition = self.data.get("agent") if group.key == "agent" else self.data["followers"][group.index - 1]["agent"]
        key = (json.dumps(definition, sort_keys=True, default=str) + "|" + str(group.agent_dir)
               + f"|n={group.count}")   # the parameter table has one row per follower
        if isinstance(group.agent_spec, UrdfAgentSpec):   # the model also depends on the URDF file's content
            key += "|" + hashlib.sha256(group.agent_spec.urdf.read_bytes()).hexdigest()
        model = _MODEL_CACHE.get(key)
        if model is None:
            model = build_agent(group.agent_spec, self.sources)
            if len(_MODEL_CACHE) >= _MODEL_CACHE_SIZE:
                _MODEL_CACHE.pop(next(iter(_MODEL_CACHE)))
            _MODEL_CACHE[key] = model
        return model

    @property
    def n(self) -> int:
        return self.network.n

    @property
    def dof(self) -> int:
        return self.groups[0].agent_spec.dof

    @cached_property
    def Lambda(self) -> np.ndarray:
        """Adaptive controller: Λ_i, shape (n, r, r) (one structure; per group: ``Lambda_of``)."""
        self._single("controller.Lambda of every follower at once")
        return np.concatenate([self.Lambda_of(g) for g in self.groups])

    def Lambda_of(self, group: FollowerGroup) -> np.ndarray:
        """Adaptive controller: Λ_i of the group's followers, (count, r, r) with the group's r."""
        self._need_controller("adaptive")
        r, v = self.group_model(group).n_theta, self.controller.Lambda
        per = isinstance(v, list) and v and all(isinstance(m, list) and m and all(isinstance(row, list) for row in m)
                                                for m in v)
        if per and len(self.groups) > 1:
            if len(v) != self.n:
                raise self.sources.error("controller.Lambda", f"expected one matrix per follower ({self.n}), got {len(v)}")
            v = v[group.first:group.first + group.count]
        return spd_blocks(v, "controller.Lambda", self.sources, group.count, r,
                          "Lambda" if len(self.groups) == 1 else f"Lambda of {group.describe()}")

    @cached_property
    def theta_hat0(self) -> np.ndarray:
        """Adaptive controller: Θ̂_i(0), shape (n, r). A number fills every entry; a list of r values is
        shared by every follower; a list of n lists gives one per follower (per group: ``theta_hat0_of``)."""
        self._single("controller.theta_hat0 of every follower at once")
        return np.concatenate([self.theta_hat0_of(g) for g in self.groups])

    def theta_hat0_of(self, group: FollowerGroup) -> np.ndarray:
        """Adaptive controller: Θ̂_i(0) of the group's followers, (count, r) with the group's r."""
        self._need_controller("adaptive")
        r, n = self.group_model(group).n_theta, group.count
        v, key = self.controller.theta_hat0, "controller.theta_hat0"
        if isinstance(v, list) and v and all(isinstance(row, list) for row in v):
            if len(self.groups) > 1:
                if len(v) != self.n:
                    raise self.sources.error(key, f"expected one list per follower ({self.n}), got {len(v)}")
                v = v[group.first:group.first + group.count]
            return check_matrix(v, key, self.sources, (n, r))
        if isinstance(v, list):
            return np.tile(check_vector(v, key, self.sources, r), (n, 1))
        return np.full((n, r), check_vector([v], key, self.sources, 1)[0])

    def _need_controller(self, kind: str | None = None) -> None:
        if self.controller is None:
            raise self.sources.error("controller", "this command needs a [controller] table")
        if kind is not None and self.controller.kind != kind:
            raise self.sources.error("controller.kind", f"expected '{kind}', got '{self.controller.kind}'")

    def require(self, *sections: str) -> None:
        """Raise a SpecError naming the first missing section (e.g. ``spec.require('trigger', 'initial')``)."""
        for s in sections:
            if getattr(self, s) is None:
                raise self.sources.error(s, f"this command needs a [{s}] table")

    def with_overrides(self, overrides: Mapping[str, Any] | Iterable[str]) -> "Spec":
        """A new Spec with dotted keys replaced (values as Python objects or ``KEY=VALUE`` strings)."""
        sources = self.sources.copy()
        data = apply_overrides(self.data, normalise_overrides(overrides), sources)
        return Spec(data, path=self.path, sources=sources, agent_dir=self.agent_dir, group_dirs=self.group_dirs)

    def __repr__(self) -> str:
        kind = self.controller.kind if self.controller else None
        return f"<Spec {self.name!r}: {self.n} followers, dof {self.dof}, controller {kind}>"


def load_spec(path: str | Path, overrides: Mapping[str, Any] | Iterable[str] | None = None) -> Spec:
    """Read, include, override and validate a spec file. Raises ``elgen.SpecError``."""
    path = Path(path)
    data = read_toml(path)
    sources = Sources(str(path))
    agent_dir = resolve_agent_include(data, path, sources)
    group_dirs = resolve_group_includes(data, path, sources)
    data = apply_overrides(data, normalise_overrides(overrides), sources)
    return Spec(data, path=path, sources=sources, agent_dir=agent_dir, group_dirs=group_dirs)


def spec_from_dict(data: Mapping, *, name: str = "spec", base_dir: str | Path = ".") -> Spec:
    """Build a spec from an in-memory dict (same schema as the TOML file); includes resolve against base_dir."""
    data = copy.deepcopy(dict(data))
    fake = Path(base_dir) / f"{name}.toml"
    sources = Sources(f"<{name}>")
    agent_dir = resolve_agent_include(data, fake, sources)
    group_dirs = resolve_group_includes(data, fake, sources)
    data.setdefault("name", name)
    return Spec(data, path=None, sources=sources, agent_dir=agent_dir, group_dirs=group_dirs)


__all__ = ["Spec", "load_spec", "spec_from_dict", "SpecError", "TOP_LEVEL"]
