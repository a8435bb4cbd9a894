"""Arms on a Dask cluster (bha_ros.learn.dask_vector_env): the same arms as one ArmVectorEnv,
against a local cluster on 127.0.0.1."""
from __future__ import annotations

import numpy as np
import pytest

from bha_ros.errors import BhaError
from bha_ros.learn.vector_env import ArmVectorEnv
from bha_ros.sensed_arm import ArmChain

distributed = pytest.importorskip("distributed")  # pinned in requirements.txt

from bha_ros.learn.dask_vector_env import DaskVectorEnv  # noqa: E402

FILES = {"arm_config": "config/arm.yaml", "pot_calibration": "config/string_pots.yaml"}
CHAIN = ArmChain(estimator_correction=False)


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as c:
        yield c


def test_arms_on_the_cluster_are_the_arms_of_one_vector_env(cluster):
    assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    remote = DaskVectorEnv(cluster.scheduler_address, 5, parts=2, task="track", chain=CHAIN, **FILES)
    local = ArmVectorEnv(5, "track", chain=CHAIN, **FILES)
    assert len(remote.actors) == 2
    actions = np.random.default_rng(5).uniform(-1, 1, (6, 5, 6)).astype(np.float32)
    obs_r, _ = remote.reset(seed=20)
    obs_l, _ = local.reset(seed=20)
    np.testing.assert_array_equal(obs_r, obs_l)
    for a in actions:
        r, l_ = remote.step(a), local.step(a)
        for x, y in zip(r[:4], l_[:4]):
            np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(r[4]["tip_error_m"], l_[4]["tip_error_m"])
    assert remote.observation_space.contains(obs_r)


def test_bad_cluster_input_is_a_one_line_error(cluster):
    with pytest.raises(BhaError, match=r"parts = 3: must be a whole number in 1..num_envs \(2\)"):
        DaskVectorEnv(cluster.scheduler_address, 2, parts=3, **FILES)
    with pytest.raises(BhaError, match="--dask tcp://127.0.0.1:1: cannot reach a Dask scheduler there"):
        DaskVectorEnv("tcp://127.0.0.1:1", 2, parts=1, **FILES)
