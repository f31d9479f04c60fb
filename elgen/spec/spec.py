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
from .loader import Sources, apply_overrides, normalise_overrides, read_toml, resolve_agent_include
from .schema import (AgentSpec, ControllerSpec, DesignOptions, InitialSpec, SimulationSpec, TriggerSpec, parse_agent,
                     parse_controller, parse_design, parse_initial, parse_network, parse_simulation, parse_trigger,
                     spd_blocks)
from .table import Table, check_matrix, check_vector
from .urdf_agent import UrdfAgentSpec, is_urdf_agent, parse_urdf_agent

_MODEL_CACHE: dict = {}
_MODEL_CACHE_SIZE = 16

TOP_LEVEL = ("name", "description", "agent", "network", "controller", "trigger", "initial", "simulation", "design")


class Spec:
    """A validated spec. ``data`` is the merged raw content (includes inlined, overrides applied)."""

    def __init__(self, data: dict, *, path: Path | None, sources: Sources, agent_dir: Path):
        self.data = data
        self.path = path
        self.sources = sources
        self.agent_dir = agent_dir
        self._validate()

    # -- validation ----------------------------------------------------------------------------
    def _validate(self) -> None:
        top = Table(self.data, "", self.sources)
        stem = self.path.stem if self.path else "spec"
        self.name = top.string("name", stem)
        self.description = top.string("description", "")
        self.network: Network = parse_network(top.sub("network", required=True))
        n = self.network.n
        agent_table = top.sub("agent", required=True)
        parse = parse_urdf_agent if is_urdf_agent(agent_table) else parse_agent
        self.agent_spec: AgentSpec | UrdfAgentSpec = parse(agent_table, n, self.agent_dir)
        p = self.agent_spec.dof

        ct = top.sub("controller")
        self.controller: ControllerSpec | None = parse_controller(ct, n, p) if ct is not None else None
        tt = top.sub("trigger")
        if tt is not None and self.controller is None:
            raise self.sources.error("trigger", "a [trigger] needs a [controller] (its keys depend on the controller)")
        self.trigger: TriggerSpec | None = (parse_trigger(tt, self.controller.kind, n) if tt is not None else None)
        it = top.sub("initial")
        self.initial: InitialSpec | None = parse_initial(it, n, p) if it is not None else None
        self.simulation: SimulationSpec = parse_simulation(top.sub("simulation"))
        self.design_options: DesignOptions = parse_design(top.sub("design"), p)
        top.finish()

        if self.controller is not None and self.controller.kind == "variable_gain":
            from ..network import GraphError
            try:
                self.network.require_undirected_followers()
            except GraphError as exc:
                raise self.sources.error("network", f"{exc} (controller.kind = 'variable_gain')") from None

    # -- derived objects -----------------------------------------------------------------------
    @cached_property
    def agent(self):
        """The AgentModel (CasADi SX, NumPy evaluation helpers), built on first use.

        Models are cached per process by their agent definition, so the many specs of a sweep that
        differ only in gains or initial conditions share one model."""
        from ..model import build_agent
        key = (json.dumps(self.data.get("agent"), sort_keys=True, default=str) + "|" + str(self.agent_dir)
               + f"|n={self.n}")   # the parameter table has one row per follower
        if isinstance(self.agent_spec, UrdfAgentSpec):   # the model also depends on the URDF file's content
            key += "|" + hashlib.sha256(self.agent_spec.urdf.read_bytes()).hexdigest()
        model = _MODEL_CACHE.get(key)
        if model is None:
            model = build_agent(self.agent_spec, self.sources)
            if len(_MODEL_CACHE) >= _MODEL_CACHE_SIZE:
                _MODEL_CACHE.pop(next(iter(_MODEL_CACHE)))
            _MODEL_CACHE[key] = model
        return model

    @property
    def n(self) -> int:
        return self.network.n

    @property
    def dof(self) -> int:
        return self.agent_spec.dof

    @cached_property
    def Lambda(self) -> np.ndarray:
        """Adaptive controller: Λ_i, shape (n, r, r)."""
        self._need_controller("adaptive")
        r = self.agent.n_theta
        return spd_blocks(self.controller.Lambda, "controller.Lambda", self.sources, self.n, r, "Lambda")

    @cached_property
    def theta_hat0(self) -> np.ndarray:
        """Adaptive controller: Θ̂_i(0), shape (n, r). A number fills every entry; a list of r values is
        shared by every follower; a list of n lists gives one per follower."""
        self._need_controller("adaptive")
        r, n = self.agent.n_theta, self.n
        v, key = self.controller.theta_hat0, "controller.theta_hat0"
        if isinstance(v, list) and v and all(isinstance(row, list) for row in v):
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
        return Spec(data, path=self.path, sources=sources, agent_dir=self.agent_dir)

    def __repr__(self) -> str:
        kind = self.controller.kind if self.controller else None
        return f"<Spec {self.name!r}: {self.n} followers, dof {self.dof}, controller {kind}>"


def load_spec(path: str | Path, overrides: Mapping[str, Any] | Iterable[str] | None = None) -> Spec:
    """Read, include, override and validate a spec file. Raises ``elgen.SpecError``."""
    path = Path(path)
    data = read_toml(path)
    sources = Sources(str(path))
    agent_dir = resolve_agent_include(data, path, sources)
    data = apply_overrides(data, normalise_overrides(overrides), sources)
    return Spec(data, path=path, sources=sources, agent_dir=agent_dir)


def spec_from_dict(data: Mapping, *, name: str = "spec", base_dir: str | Path = ".") -> Spec:
    """Build a spec from an in-memory dict (same schema as the TOML file); includes resolve against base_dir."""
    data = copy.deepcopy(dict(data))
    fake = Path(base_dir) / f"{name}.toml"
    sources = Sources(f"<{name}>")
    agent_dir = resolve_agent_include(data, fake, sources)
    data.setdefault("name", name)
    return Spec(data, path=None, sources=sources, agent_dir=agent_dir)


__all__ = ["Spec", "load_spec", "spec_from_dict", "SpecError", "TOP_LEVEL"]
