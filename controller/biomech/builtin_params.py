"""Numbers of the built-in shoulder model (written by controller.biomech.derive_builtin; do not edit).

Source: the generic Thoracoscapular Shoulder Model, A. Seth, M. Dong, R. Matias, S. Delp, "Muscle contributions
to upper-extremity movement and work from a musculoskeletal model of the human shoulder", Frontiers in
Neurorobotics 2019 (parameters from van der Helm and Klein-Breteler); the file as kept in opensim-org/opensim-core
(OpenSim/Tests/shared/ThoracoscapularShoulderModel.osim), Apache License 2.0. The scapula is fixed at the model's
default clavicle and scapulothoracic pose. Lengths in m, angles in rad, forces in N, masses in kg, inertias in kg m^2.
"""

from typing import Any

BODIES: Any = {
    "humerus": {
        "inertia": [0.011547622408340414, 0.0024009598165791765, 0.011547622408340414],
        "mass": 1.880102295169786,
        "mass_center": [0.018059994846920106, -0.14010038452973017, -0.012749884499947897],
    },
    "scapula": {
        "inertia": [0.0008856693355153217, 0.0008193403795735628, 0.0008856693355153217],
        "mass": 0.5015988674998522,
        "mass_center": [-0.054689731740849026, -0.03503135090891695, -0.043714611940415045],
    },
    "thorax": {
        "inertia": [1.147050293051913, 0.488082083684654, 1.147050293051913],
        "mass": 20.45504587680885,
        "mass_center": [-0.059099856018640096, -0.1486010070303539, 0.0],
    },
}

R_THORAX_SCAPULA: Any = [
    [0.9442954040181687, -0.17032742009298324, 0.281593252608496],
    [0.19277031076478315, 0.979767701153213, -0.0538038945114339],
    [-0.2667316952253944, 0.1050895891200313, 0.9580242069075139],
]

P_THORAX_SCAPULA: Any = [-0.040515594978250566, 0.019376273953977778, 0.14352103240336983]

GH_IN_SCAPULA: Any = [-0.009549944783472234, -0.03400136411302909, 0.008996821850851211]

GH_IN_HUMERUS: Any = [0.0, 0.0, 0.0]

GH_AXES: Any = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [-0.0846, 0.9947, -0.0584]]

GH_COORDINATES: Any = ["plane_elv", "shoulder_elv", "axial_rot"]

GH_RANGES: Any = {
    "axial_rot": [-1.57079500000002, 1.57079500000002],
    "plane_elv": [-1.5, 3.14159265],
    "shoulder_elv": [-0.78, 2.53],
}

GH_DEFAULTS: Any = {
    "axial_rot": 1.0288316440818757,
    "plane_elv": 2.8442048906321777e-11,
    "shoulder_elv": 0.3216330601677064,
}

ELBOW_IN_HUMERUS: Any = [0.0061000044831427585, -0.29040116109488806, -0.01229988504701285]

WRAPS: Any = {
    "humerus": {
        "hhead": {
            "kind": "WrapSphere",
            "quadrant": "all",
            "radius": 0.024539745611113304,
            "translation": [-0.003200001368211764, 0.004900028324595118, -0.0019999875686123655],
            "xyz_body_rotation": [0.0, 0.0, 0.0],
        },
        "hheadInfra": {
            "dimensions": [0.0298252, 0.0233659, 0.0302255],
            "kind": "WrapEllipsoid",
            "quadrant": "all",
            "translation": [9.999941776025663e-05, 0.001000005433577506, -0.004799974164664813],
            "xyz_body_rotation": [0.1419, 0.13474, 0.28117],
        },
        "hheadsupraTminor": {
            "kind": "WrapSphere",
            "quadrant": "all",
            "radius": 0.023472800149760553,
            "translation": [-0.000800000342052941, 0.0048000244811105324, 0.002299987203902396],
            "xyz_body_rotation": [0.0, 0.0, 0.0],
        },
    },
    "scapula": {
        "Infra": {
            "kind": "WrapCylinder",
            "length": 0.10116138098774374,
            "quadrant": "-y",
            "radius": 0.019735315920344755,
            "translation": [-0.05811965916373871, -0.045901911551691904, -0.04563392753754465],
            "xyz_body_rotation": [1.87, -0.543, -2.355],
        },
        "Subscapuralis": {
            "kind": "WrapCylinder",
            "length": 0.08567585543801126,
            "quadrant": "-y",
            "radius": 0.012555905670436653,
            "translation": [-0.025100932507589654, -0.03899950003847251, -0.028389876540875353],
            "xyz_body_rotation": [1.0, -1.0, 1.0],
        },
    },
    "thorax": {
        "Thorax": {
            "dimensions": [0.0740668, 0.169952, 0.0704834],
            "kind": "WrapEllipsoid",
            "quadrant": "all",
            "translation": [-0.021999879226828334, -0.14670090464761937, 0.06999836334973929],
            "xyz_body_rotation": [-0.17, -0.0383972, 0.212232],
        }
    },
}

MUSCLES: Any = {
    "Infraspinatus_I": {
        "activation_time_constant": 0.01,
        "active_force_length_minimum_value": 0.0,
        "deactivation_time_constant": 0.04,
        "fiber_damping": 0.1,
        "max_contraction_velocity": 10.0,
        "max_isometric_force": 1037.4,
        "minimum_activation": 0.01,
        "optimal_fiber_length": 0.0677,
        "pennation_angle_at_optimal": 0.0,
        "points": [
            ("scapula", [-0.09906948046256474, -0.08085326348617097, -0.08126122330926289]),
            ("humerus", [-0.017162031747030893, -0.005729995532124021, 0.024807138325052238]),
        ],
        "tendon_slack_length": 0.084,
        "wraps": ["Infra", "hheadInfra"],
    },
    "Infraspinatus_S": {
        "activation_time_constant": 0.01,
        "active_force_length_minimum_value": 0.0,
        "deactivation_time_constant": 0.04,
        "fiber_damping": 0.1,
        "max_contraction_velocity": 10.0,
        "max_isometric_force": 967.4,
        "minimum_activation": 0.01,
        "optimal_fiber_length": 0.0698,
        "pennation_angle_at_optimal": 0.0,
        "points": [
            ("scapula", [-0.08342949943231781, -0.032271286292091625, -0.08687931996938164]),
            ("humerus", [-0.014333616543501905, 0.0027190845035771852, 0.02220397300659951]),
        ],
        "tendon_slack_length": 0.05,
        "wraps": ["Infra", "hheadInfra"],
    },
    "Subscapularis_I": {
        "activation_time_constant": 0.01,
        "active_force_length_minimum_value": 0.0,
        "deactivation_time_constant": 0.04,
        "fiber_damping": 0.1,
        "max_contraction_velocity": 10.0,
        "max_isometric_force": 854.0,
        "minimum_activation": 0.01,
        "optimal_fiber_length": 0.0721,
        "pennation_angle_at_optimal": 0.0,
        "points": [
            ("scapula", [-0.09506943185949271, -0.09765394810659077, -0.0853697582593684]),
            ("humerus", [0.010983836047368828, -0.0034073409555911483, -0.01952577626248697]),
        ],
        "tendon_slack_length": 0.059,
        "wraps": ["Subscapuralis", "hhead"],
    },
    "Subscapularis_M": {
        "activation_time_constant": 0.01,
        "active_force_length_minimum_value": 0.0,
        "deactivation_time_constant": 0.04,
        "fiber_damping": 0.1,
        "max_contraction_velocity": 10.0,
        "max_isometric_force": 609.0,
        "minimum_activation": 0.01,
        "optimal_fiber_length": 0.0744,
        "pennation_angle_at_optimal": 0.08726646,
        "points": [
            ("scapula", [-0.08356950463355538, -0.05491219604263171, -0.0747435474273436]),
            ("humerus", [0.01639110456391919, 0.0009578058117038806, -0.019435076372750954]),
        ],
        "tendon_slack_length": 0.055,
        "wraps": ["Subscapuralis", "hhead"],
    },
    "Subscapularis_S": {
        "activation_time_constant": 0.01,
        "active_force_length_minimum_value": 0.0,
        "deactivation_time_constant": 0.04,
        "fiber_damping": 0.1,
        "max_contraction_velocity": 10.0,
        "max_isometric_force": 540.4,
        "minimum_activation": 0.01,
        "optimal_fiber_length": 0.0676,
        "pennation_angle_at_optimal": 0.08726646,
        "points": [
            ("scapula", [-0.07878952705587502, -0.03127119911289992, -0.09026811157056361]),
            ("humerus", [0.018000095195681718, -0.00023000183974550295, -0.011999885411722819]),
        ],
        "tendon_slack_length": 0.059,
        "wraps": ["Subscapuralis", "hhead"],
    },
    "Supraspinatus_A": {
        "activation_time_constant": 0.01,
        "active_force_length_minimum_value": 0.0,
        "deactivation_time_constant": 0.04,
        "fiber_damping": 0.1,
        "max_contraction_velocity": 10.0,
        "max_isometric_force": 543.2,
        "minimum_activation": 0.01,
        "optimal_fiber_length": 0.0554,
        "pennation_angle_at_optimal": 0.0,
        "points": [
            ("scapula", [-0.048993120109923384, 0.0013557026203117424, -0.06924730731477174]),
            ("humerus", [0.01777999647719139, 0.01764007796761999, 0.009649948268544633]),
        ],
        "tendon_slack_length": 0.031,
        "wraps": ["Thorax", "hheadsupraTminor"],
    },
    "Supraspinatus_P": {
        "activation_time_constant": 0.01,
        "active_force_length_minimum_value": 0.0,
        "deactivation_time_constant": 0.04,
        "fiber_damping": 0.1,
        "max_contraction_velocity": 10.0,
        "max_isometric_force": 326.2,
        "minimum_activation": 0.01,
        "optimal_fiber_length": 0.0591,
        "pennation_angle_at_optimal": 0.0,
        "points": [
            ("scapula", [-0.06052964869561282, -0.0013800523081562756, -0.04945256586100042]),
            ("humerus", [0.01016974078738258, 0.009567757721159895, 0.020050375624730808]),
        ],
        "tendon_slack_length": 0.025,
        "wraps": ["hheadsupraTminor"],
    },
    "TeresMinor": {
        "activation_time_constant": 0.01,
        "active_force_length_minimum_value": 0.0,
        "deactivation_time_constant": 0.04,
        "fiber_damping": 0.1,
        "max_contraction_velocity": 10.0,
        "max_isometric_force": 695.8,
        "minimum_activation": 0.01,
        "optimal_fiber_length": 0.055,
        "pennation_angle_at_optimal": 0.0,
        "points": [
            ("scapula", [-0.08436943435119763, -0.06605265322541651, -0.04228502171361554]),
            ("humerus", [-0.01587000759797049, -0.00936004973824241, 0.0108498868097777]),
        ],
        "tendon_slack_length": 0.051,
        "wraps": ["hheadsupraTminor"],
    },
}
