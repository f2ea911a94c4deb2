"""Generated URDF: in sync with the YAML, and loads in Pinocchio to the same rigid-body model."""

from importlib import resources

import numpy as np
import pinocchio as pin
from uvms_model_testutil import random_config

from uvms_model.model import UVMSModel
from uvms_model.urdf import generate_urdf


def test_urdf_file_in_sync(params):
    """The packaged URDF equals a fresh generation from the default YAML (byte-exact)."""
    path = resources.files("uvms_model").joinpath("data", "bluerov2_heavy_alpha5.urdf")
    assert path.read_text() == generate_urdf(params)


def test_urdf_model_matches_engine(params):
    """URDF + free-flyer loaded by Pinocchio: M (1e-10) and tool pose (1e-12) equal UVMSModel with added
    mass off, on 20 random configurations."""
    urdf_model = pin.buildModelFromXML(generate_urdf(params), pin.JointModelFreeFlyer())
    data = urdf_model.createData()
    fid = urdf_model.getFrameId("tool")
    m = UVMSModel(params, added_mass=False)
    rng = np.random.default_rng(50)
    assert urdf_model.nq == 11 and urdf_model.nv == 10
    for _ in range(20):
        q = random_config(rng)
        M = pin.crba(urdf_model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert np.allclose(M, m.mass_matrix(q), atol=1e-10)
        pin.framesForwardKinematics(urdf_model, data, q)
        p, R = m.forward_kinematics(q)
        assert np.allclose(data.oMf[fid].translation, p, atol=1e-12)
        assert np.allclose(data.oMf[fid].rotation, R, atol=1e-12)
