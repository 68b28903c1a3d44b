"""The MJCF model (models/stewart.xml, models/scene.xml): structure, naming, geometry, stability."""

import mujoco
import numpy as np
import pytest

from stewart_twin.core.resources import MODELS_DIR
from stewart_twin.platform.kinematics import GEOMETRY

SCENE = MODELS_DIR / "scene.xml"
LEGS = range(1, 7)


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(SCENE))


def test_both_files_compile_with_the_expected_structure(model):
    alone = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "stewart.xml"))
    for m in (model, alone):
        assert m.nv == 24  # 6 platform + 6 x (2 U-joint hinges + slide)
        assert m.nactuator == 6 and m.nu == 18 and m.na == 6
        assert m.neq == 6
        assert m.opt.timestep == pytest.approx(0.001)
        assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
        assert m.opt.gravity[2] == pytest.approx(-9.80665)


def test_source_uses_radians_and_the_probed_solver_settings(model):
    text = (MODELS_DIR / "stewart.xml").read_text()
    assert 'angle="radian"' in text
    for i in LEGS:
        eq = model.equality(f"leg_{i}_connect")
        np.testing.assert_allclose(eq.solref, [0.002, 1.0])
        np.testing.assert_allclose(eq.solimp[:3], [0.95, 0.99, 0.001])


_NAMED = {
    mujoco.mjtObj.mjOBJ_BODY: "nbody",
    mujoco.mjtObj.mjOBJ_JOINT: "njnt",
    mujoco.mjtObj.mjOBJ_GEOM: "ngeom",
    mujoco.mjtObj.mjOBJ_SITE: "nsite",
    mujoco.mjtObj.mjOBJ_CAMERA: "ncam",
    mujoco.mjtObj.mjOBJ_LIGHT: "nlight",
    mujoco.mjtObj.mjOBJ_MATERIAL: "nmat",
    mujoco.mjtObj.mjOBJ_TEXTURE: "ntex",
    mujoco.mjtObj.mjOBJ_EQUALITY: "neq",
    mujoco.mjtObj.mjOBJ_ACTUATOR: "nactuator",
    mujoco.mjtObj.mjOBJ_SENSOR: "nsensor",
    mujoco.mjtObj.mjOBJ_KEY: "nkey",
}


def test_every_element_is_named(model):
    unnamed = []
    for obj, count in _NAMED.items():
        start = 1 if obj == mujoco.mjtObj.mjOBJ_BODY else 0  # body 0 is the world
        for i in range(start, getattr(model, count)):
            if not mujoco.mj_id2name(model, obj, i):
                unnamed.append((obj.name, i))
    assert unnamed == []
    assert model.ncam >= 1 and model.nlight >= 1


def test_mjcf_geometry_equals_the_kinematics(model):
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
    mujoco.mj_forward(model, d)
    pf = model.body("platform")
    assert pf.pos[2] == pytest.approx(GEOMETRY.neutral_height_m, abs=1e-9)
    for i in LEGS:
        np.testing.assert_allclose(
            d.site(f"base_joint_{i}").xpos, GEOMETRY.base_joints_m[i - 1], atol=1e-9
        )
        np.testing.assert_allclose(
            model.site(f"platform_joint_{i}").pos, GEOMETRY.platform_joints_m[i - 1], atol=1e-9
        )
        # The cylinder body sits on b_i; the slide joint's ref is the neutral leg length.
        np.testing.assert_allclose(
            d.body(f"leg_{i}_cylinder").xpos, GEOMETRY.base_joints_m[i - 1], atol=1e-9
        )
        jnt = model.joint(f"leg_{i}_slide")
        assert model.qpos0[jnt.qposadr[0]] == pytest.approx(
            GEOMETRY.neutral_leg_lengths_m[i - 1], abs=1e-9
        )
        np.testing.assert_allclose(jnt.range, [GEOMETRY.rod_min_m, GEOMETRY.rod_max_m])
        # In the home keyframe the rod tip meets the platform joint (closed chain), up to the
        # loaded connects' static compliance (the keyframe is the settled state).
        np.testing.assert_allclose(
            d.site(f"leg_{i}_tip").xpos, d.site(f"platform_joint_{i}").xpos, atol=1e-4
        )
    ctrl_pos = model.actuator_ctrladr[[model.actuator(f"leg_{i}").id for i in LEGS]]
    np.testing.assert_allclose(
        model.actuator_ctrlrange[ctrl_pos], [[GEOMETRY.rod_min_m, GEOMETRY.rod_max_m]] * 6
    )


def test_home_keyframe_is_statically_balanced(model):
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
    q0 = d.qpos.copy()
    for _ in range(1000):
        mujoco.mj_step(model, d)
    assert np.max(np.abs(d.qvel)) < 1e-4
    # Only the connect constraints' static compliance (about 25 um) moves the platform.
    assert np.max(np.abs(d.qpos[-7:-4] - q0[-7:-4])) < 5e-5


def test_two_seconds_of_random_in_range_controls_give_no_warning(model):
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
    rng = np.random.default_rng(42)
    ids = [model.actuator(f"leg_{i}").id for i in LEGS]
    adr = model.actuator_ctrladr[ids]
    lo, hi = model.actuator_ctrlrange[adr].T
    slew = model.actuator_dynprm[ids, 1]
    ff0 = model.key("home").ctrl[adr + 2].copy()
    tips = [model.site(f"leg_{i}_tip").id for i in LEGS]
    qs = [model.site(f"platform_joint_{i}").id for i in LEGS]
    worst = 0.0
    for k in range(2000):
        if k % 10 == 0:
            d.ctrl[adr] = rng.uniform(lo, hi)
            d.ctrl[adr + 1] = rng.uniform(-slew, slew)
            d.ctrl[adr + 2] = ff0 * rng.uniform(0.8, 1.2, size=6)
        mujoco.mj_step(model, d)
        worst = max(
            worst, float(np.max(np.linalg.norm(d.site_xpos[tips] - d.site_xpos[qs], axis=1)))
        )
    assert [int(w.number) for w in d.warning] == [0] * len(d.warning)
    assert np.all(np.isfinite(d.qpos))
    assert d.time == pytest.approx(2.0)  # no silent reset
    assert worst < 5e-3  # the chain holds even under violent random commands
