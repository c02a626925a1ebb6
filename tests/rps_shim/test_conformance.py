"""Every V2 name of the Robotarium API page exists with the documented signature, defaults and constants."""

import importlib
import inspect

import numpy as np
import pytest

NOTHING = inspect.Parameter.empty
PI = np.pi

# module -> name -> [(parameter, default or NOTHING), ...]  (from shared/robotarium-api.md)
V2 = {
    "rps.utilities.transformations": {
        "create_si_to_uni_dynamics": [("linear_velocity_gain", 1), ("angular_velocity_limit", PI)],
        "create_si_to_uni_dynamics_with_backwards_motion": [
            ("linear_velocity_gain", 1),
            ("angular_velocity_limit", PI),
        ],
        "create_si_to_uni_mapping": [("projection_distance", 0.05)],
        "create_uni_to_si_mapping": [("projection_distance", 0.05)],
    },
    "rps.utilities.controllers": {
        "create_si_position_controller": [
            ("x_velocity_gain", 0.8),
            ("y_velocity_gain", 0.8),
            ("velocity_magnitude_limit", 0.15),
        ],
        "create_uni_position_controller": [
            ("x_velocity_gain", 0.8),
            ("y_velocity_gain", 0.8),
            ("velocity_magnitude_limit", 0.15),
            ("projection_distance", 0.03),
        ],
        "create_pose_controller_clf": [
            ("approach_angle_gain", 1),
            ("desired_angle_gain", 2.7),
            ("rotation_error_gain", 1),
            ("wheel_velocity_limit", 10.0),
            ("wheel_radius", 0.016),
            ("base_length", 0.105),
        ],
        "create_pose_controller_hybrid": [
            ("linear_velocity_gain", 0.8),
            ("angular_velocity_limit", PI),
            ("velocity_magnitude_limit", 0.15),
            ("position_error", 0.03),
            ("position_epsilon", 0.01),
            ("rotation_error", 0.05),
        ],
        "create_pose_parking_controller_clf": [
            ("approach_angle_gain", 1),
            ("desired_angle_gain", 2.7),
            ("rotation_error_gain", 1),
            ("wheel_velocity_limit", 10.0),
            ("wheel_radius", 0.016),
            ("base_length", 0.105),
            ("position_error", 0.05),
            ("rotation_error", 0.2),
        ],
        "create_pose_parking_controller_hybrid": [
            ("linear_velocity_gain", 0.8),
            ("angular_velocity_limit", PI),
            ("velocity_magnitude_limit", 0.15),
            ("position_error", 0.05),
            ("position_epsilon", 0.01),
            ("rotation_error", 0.2),
        ],
    },
    "rps.utilities.graph": {
        "completeGL": [("n", NOTHING)],
        "cycleGL": [("n", NOTHING)],
        "lineGL": [("n", NOTHING)],
        "random_connectedGL": [("v", NOTHING), ("e", NOTHING)],
        "randomGL": [("v", NOTHING), ("e", NOTHING)],
        "delta_disk_neighbors": [("poses", NOTHING), ("agent", NOTHING), ("delta", NOTHING)],
        "topological_neighbors": [("L", NOTHING), ("agent", NOTHING)],
    },
    "rps.utilities.misc": {
        "generate_random_poses": [("N", NOTHING), ("spacing", 0.5), ("width", 3.0), ("height", 1.8)],
        "generate_random_positions": [("N", NOTHING), ("spacing", 0.5), ("width", 3.0), ("height", 1.8)],
        "generate_initial_poses": [("N", NOTHING), ("width", 3.0), ("height", 1.0)],
        "create_at_pose": [("position_error", 0.05), ("rotation_error", 0.2)],
        "create_at_position": [("position_error", 0.05)],
        "rotation_matrix": [("theta", NOTHING)],
        "determine_font_size": [("robotarium_instance", NOTHING), ("font_height_meters", NOTHING)],
        "unique_filename": [("file_name", NOTHING)],
    },
    "rps.utilities.sensors": {
        "simulate_distance_sensors": [
            (p, NOTHING)
            for p in (
                "poses",
                "obstacles",
                "distance_sensors_orientation",
                "robot_diameter",
                "robot_center_offset",
                "distance_sensor_range",
                "distance_sensor_error",
                "distance_sensor_dropout_prob",
                "distance_sensor_outlier_prob",
            )
        ],
        "simulate_distance_sensors_without_robots": [
            (p, NOTHING)
            for p in (
                "poses",
                "obstacles",
                "distance_sensors_orientation",
                "distance_sensor_range",
                "distance_sensor_error",
                "distance_sensor_dropout_prob",
                "distance_sensor_outlier_prob",
            )
        ],
    },
}

ROBOTARIUM_PARAMS = [
    ("number_of_robots", -1),
    ("show_figure", False),
    ("initial_conditions", np.array([])),
    ("use_distance_sensors", False),
    ("obstacles", None),
    ("sim_in_real_time", True),
    ("skip_initialization", False),
    ("show_arena_boundaries", True),
    ("show_robot_patches", True),
    ("show_distance_endpoints", True),
    ("show_distance_rays", False),
    ("show_obstacles", True),
]

CONSTANTS = {
    "TIME_STEP": 0.033,
    "MAX_LINEAR_VELOCITY": 0.2,
    "ROBOT_DIAMETER": 0.11,
    "WHEEL_RADIUS": 0.016,
    "BASE_LENGTH": 0.11,
    "COLLISION_DIAMETER": 0.135,
    "COLLISION_OFFSET": 0.025,
    "CENTER_OFFSET": 0.01,
    "MAX_WHEEL_VELOCITY": 12.5,
    "MAX_ANGULAR_VELOCITY": 2 * (0.016 / 0.11) * (0.2 / 0.016),
    "DISTANCE_SENSOR_RANGE": 1.2,
    "DISTANCE_SENSOR_ERROR": 0.03,
    "DISTANCE_SENSOR_DROPOUT_PROB": 0.035,
    "DISTANCE_SENSOR_OUTLIER_PROB": 0.014,
    "ENCODER_COUNTS_PER_REVOLUTION": 28,
    "MOTOR_GEAR_RATIO": 100.37,
    "ENCODER_NOISE_STD": 0.25,
    "MAGNETOMETER_Z_AVG": -39.8594,
    "MAGNETOMETER_XY_AVG": 6.0712,
    "ORIENTATION_NOISE_STD": 0.310830,
}
ARRAY_CONSTANTS = {
    "BOUNDARIES": [-1.6, 1.6, -1.0, 1.0],
    "ACCELEROMETER_NOISE_STDS": [0.012929, 0.012127, 0.052979],
    "GYRO_NOISE_STDS": [0.001663, 0.001216, 0.002372],
    "MAGNETOMETER_NOISE_STDS": [3.275843, 2.365798, 5.232685],
    "IMU_ORIENTATION": [0.0594 - 0.00319, 0.0344628 - 0.0475, 0.0],
    "DISTANCE_SENSORS_ORIENTATION": [
        [-0.04, 0, 0.04, 0.05, 0.04, 0, -0.04],
        [0.04, 0.06, 0.05, 0, -0.05, -0.06, -0.04],
        [PI, PI / 2, PI / 4, 0, -PI / 4, -PI / 2, -PI],
    ],
}


def _same_default(a, b):
    if isinstance(b, np.ndarray) or isinstance(a, np.ndarray):
        return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape == b.shape and np.array_equal(a, b)
    return type(a) is type(b) and a == b if not isinstance(b, float) else isinstance(a, (int, float)) and a == b


def _check_signature(func, expected):
    params = list(inspect.signature(func).parameters.values())
    assert [p.name for p in params] == [name for name, _ in expected]
    for p, (name, default) in zip(params, expected, strict=False):
        assert p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD, name
        if default is NOTHING:
            assert p.default is NOTHING, name
        else:
            assert _same_default(p.default, default), f"{func.__name__}({name}={p.default!r}), expected {default!r}"


CASES = [(mod, name, params) for mod, names in V2.items() for name, params in names.items()]


@pytest.mark.parametrize("module, name, params", CASES, ids=[f"{m.split('.')[-1]}.{n}" for m, n, _ in CASES])
def test_v2_function_signature(module, name, params):
    mod = importlib.import_module(module)
    assert name in mod.__all__
    _check_signature(getattr(mod, name), params)


def test_robotarium_signature_matches_v2():
    from rps.robotarium import Robotarium

    _check_signature(Robotarium, ROBOTARIUM_PARAMS)
    params = list(inspect.signature(Robotarium.__init__).parameters)
    assert params[0] == "self" and params[1:] == [n for n, _ in ROBOTARIUM_PARAMS]


def test_robotarium_methods_exist_with_v2_signatures():
    from rps.robotarium import Robotarium
    from rps.robotarium_abc import ARobotarium

    assert issubclass(Robotarium, ARobotarium)
    expected = {
        "get_poses": [],
        "step": [],
        "debug": [],
        "set_velocities": ["ids", "velocities"],
        "get_distances": [],
        "get_distance_endpoints": [],
        "get_accelerations": [],
        "get_orientations": [],
        "get_magnetic_fields": [],
        "get_gyros": [],
        "get_encoders": [],
        "robot_colormap": [],
        "validation_report": [],
        "validation_report_json": [],
        "call_at_scripts_end": [],
        "initialize": ["initial_conditions"],
        "simulate_encoder_readings": [],
        "simulate_accelerations": [],
        "simulate_gyros": [],
        "simulate_magnetometers": [],
        "simulate_orientations": [],
    }
    for name, args in expected.items():
        assert list(inspect.signature(getattr(Robotarium, name)).parameters)[1:] == args, name


@pytest.mark.parametrize("name", sorted(CONSTANTS))
def test_scalar_constants(name):
    from rps.robotarium import Robotarium
    from rps.robotarium_abc import ARobotarium

    assert getattr(ARobotarium, name) == pytest.approx(CONSTANTS[name], rel=1e-12)
    assert getattr(Robotarium, name) == getattr(ARobotarium, name)


@pytest.mark.parametrize("name", sorted(ARRAY_CONSTANTS))
def test_array_constants(name):
    from rps.robotarium_abc import ARobotarium

    value = getattr(ARobotarium, name)
    assert isinstance(value, np.ndarray)
    np.testing.assert_allclose(value, np.array(ARRAY_CONSTANTS[name]), rtol=0, atol=1e-15)
    with pytest.raises(ValueError):
        value[0] = 0  # read-only: a script cannot change a constant for everyone


def test_module_layout_and_all():
    for module in ("rps", "rps.robotarium", "rps.robotarium_abc", "rps.utilities", "rps.compat", "rps.errors"):
        mod = importlib.import_module(module)
        assert isinstance(mod.__all__, list) and mod.__all__
    import rps.robotarium as robotarium

    assert "Robotarium" in robotarium.__all__
