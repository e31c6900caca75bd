"""Oracle service: shortest paths on a scenario's map, as a Zenoh queryable at
``zenav/oracle/**``. Training and evaluation only: deployment never calls it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from zenav import keys
from zenav.msg import OracleReply, OracleRequest
from zenav.node import In, Out, Service, main
from zenav.planning.oracle import Oracle, load_oracle_config
from zenav.worlds.scenario import Scenario, load_scenario


@dataclass(frozen=True)
class OracleServiceConfig:
    """oracle: the core's config file. max_scenarios: scenarios kept loaded."""

    oracle: str = "config/oracle.yaml"
    max_scenarios: int = 8


class OracleService(Service[OracleServiceConfig]):
    """Oracle: A* / any-angle / OMPL shortest paths for training and evaluation."""

    name = "oracle"
    config_type = OracleServiceConfig

    @classmethod
    def ports(cls, cfg: OracleServiceConfig) -> tuple[list[In], list[Out]]:
        return [In(keys.oracle_all(), OracleRequest, "on_query", query=True, absolute=True)], []

    def setup(self) -> None:
        self.core = Oracle(load_oracle_config(self.cfg.oracle))
        self.scenarios: dict[str, Scenario] = {}

    def on_query(self, req: OracleRequest) -> OracleReply:
        try:
            sc = self.scenarios.get(req.scenario)
            if sc is None:
                sc = load_scenario(req.scenario)
                if len(self.scenarios) >= self.cfg.max_scenarios:
                    self.scenarios.pop(next(iter(self.scenarios)))
                self.scenarios[req.scenario] = sc
            sp = self.core.shortest(
                sc,
                (float(req.start[0]), float(req.start[1])),
                (float(req.goal[0]), float(req.goal[1])),
            )
        except Exception as e:
            self.note_error(keys.oracle(), type(e).__name__, str(e))
            return OracleReply(ok=False, error=f"{type(e).__name__}: {e}")
        if not sp.reachable:
            return OracleReply(ok=False, error="goal unreachable from start")
        return OracleReply(
            ok=True,
            astar_length=sp.astar_length,
            length=sp.length,
            path=np.asarray(sp.path, np.float64),
        )


SERVICE = OracleService

if __name__ == "__main__":
    raise SystemExit(main(OracleService))
