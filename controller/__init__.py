"""cuffguard's real-time side: strain maps, unsafe zones, the per-tick safe reference, shoulder
kinematics, the impedance law, the robot model, the backends and the control process.

Packages (each with a public __init__; import the public names from the package):
    maps        StrainMapSet: strain[ar, pe, se, tendon] in percent on a uniform grid in degrees; its file format
    zones       Ellipse, mvee, ZoneSet, compute_zones: DBSCAN clusters of unsafe grid points -> ellipses, per map
    safety      SafetyField: the safe reference angles for a shoulder pose; RangeOfMotion
    biomech     strain maps from an OpenSim model (scaling, tendon groups, generation, validation)
    robot       the KUKA LBR iiwa 7 R800: description, RobotModel (Pinocchio)
    backends    the Backend protocol and the MuJoCo stand-in with a simulated patient
    control     the control process: control law, command guard, exercise modes, session loop, log
Modules (one concept each):
    arm         the patient's arm: de Leva segments and the wrench that carries its weight (F_g)
    shoulder    ShoulderFrame: shoulder angles <-> end-effector pose, wrench -> shoulder torques
    impedance   Cartesian impedance wrench with double-diagonalisation damping
    rotations   rotations about the principal axes, their validation, the SO(3) logarithm
    atomic_file atomic file writes: the old file or the complete new one, never part of one
    validate    finite-vector input checks shared by the packages
    errors      the exception root of this package
"""
