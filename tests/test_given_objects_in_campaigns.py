"""A campaign on a scenario holding objects given from Python is refused before any run.

The runs are built from each draw's scenario table alone — in other processes
and by ``uvms-opt simulate`` of a run file — which records only a digest or a
description of a UVMS or trajectory given from Python.
"""

import numpy as np
import pytest

import uvms_opt
from uvms_opt.campaign import SerialExecutor, run_campaign
from uvms_opt.exceptions import ParameterError
from uvms_opt.planning import HalfSineProfile, PolylinePath, Trajectory
from uvms_opt.sim import load


def _refused(scenario, tmp_path, words):
    out = tmp_path / "campaign"
    with pytest.raises(ParameterError, match="a campaign runs each draw") as info:
        run_campaign(scenario, ["proposed_c1"], 2, executor=SerialExecutor(), out=out)
    assert info.value.field == "scenario" and words in info.value.message
    assert "\n" not in str(info.value) and not out.exists()  # refused before anything is written


def test_parameters_given_from_python_are_refused_up_front(tmp_path):
    params = uvms_opt.load_model().params.with_payload(1.0, 9.81)  # not the paper's: a digest
    _refused(load("line").with_parameters(params), tmp_path, "with_parameters")


def test_a_trajectory_given_from_python_is_refused_up_front(tmp_path, model):
    pose = model.forward_kinematics(model.initial_state()[0])
    path = PolylinePath(pose[:3, 3] + np.array([[0, 0, 0], [0.3, 0, 0]]))
    traj = Trajectory(path, HalfSineProfile.from_length(path.length, 1.0, 1.0, 1.0), pose[:3, :3])
    _refused(load("line").with_trajectory(traj), tmp_path, "with_trajectory")
