"""Build a :class:`~tvsmc.plants.rigid_tree.RigidTree` from a URDF file, through Pinocchio.

Pinocchio (``pip install "tvsmc[urdf]"``) parses the kinematic tree and merges the links
below fixed joints into the inertia of the moving body that carries them; this module reads
its tables (joint placements, axes, body inertias, gravity, effort and velocity limits). The
URDF is checked first, element by element, so that a bad file stops with a message naming
the file, the element and the value.

Supported joints: ``revolute``, ``continuous`` (a revolute joint without limits),
``prismatic`` and ``fixed`` (merged). A ``floating`` or ``planar`` joint, or a floating base,
is an error.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .._registry import Key, register
from .rigid_tree import KERNELS, RigidTree, RigidTreeModel

__all__ = ["from_urdf", "from_config", "robot_urdf", "TWO_LINK_URDF"]

#: The paper's two-link arm (spec section 5) as a URDF shipped with the package.
TWO_LINK_URDF = Path(__file__).resolve().parent / "data" / "two_link.urdf"

_SUPPORTED = ("revolute", "continuous", "prismatic", "fixed")
_PIN_TYPES = {
    "JointModelRX": "revolute", "JointModelRY": "revolute", "JointModelRZ": "revolute",
    "JointModelRevoluteUnaligned": "revolute",
    "JointModelRUBX": "continuous", "JointModelRUBY": "continuous", "JointModelRUBZ": "continuous",
    "JointModelRevoluteUnboundedUnaligned": "continuous",
    "JointModelPX": "prismatic", "JointModelPY": "prismatic", "JointModelPZ": "prismatic",
    "JointModelPrismaticUnaligned": "prismatic",
}


def from_urdf(path, payload_frame: str | None = None, payload: float = 0.0, payload_com=(0.0, 0.0, 0.0),
              payload_inertia=None, lock_joints=None) -> RigidTree:
    """Read a fixed-base arm from a URDF file.

    Parameters
    ----------
    path : str or path-like
        The URDF file.
    payload_frame : str, optional
        Name of a link or joint frame of the URDF that carries the payload (e.g. a tool
        frame); default the frame of the last joint.
    payload : float
        Payload mass [kg], >= 0 (default 0).
    payload_com : array_like, shape (3,)
        Payload centre of mass in the payload frame [m].
    payload_inertia : array_like, shape (3, 3), optional
        Payload inertia about its centre, payload-frame axes [kg m^2] (default 0: a point mass).
    lock_joints : dict of str to float, or sequence of str, optional
        Joints to lock (at the given positions, default 0) and merge into their parent body,
        e.g. the fingers of a gripper (``pinocchio.buildReducedModel``).

    Returns
    -------
    RigidTree
        With ``torque_limit`` and ``velocity_limit`` from the joints' ``<limit effort velocity>``
        (inf where absent or 0) and ``source`` the path.

    Raises
    ------
    ValueError
        Missing or malformed file, floating base, unsupported joint type, a link with a
        mass <= 0 or an inertia that is not positive definite (a link with mass 0 and inertia 0
        is massless and allowed), an unknown payload frame or
        locked joint; the message names the file, the element and the value.
    ImportError
        If Pinocchio is not installed (it comes with the ``urdf`` extra).

    Examples
    --------
    >>> from tvsmc.plants.urdf import TWO_LINK_URDF, from_urdf
    >>> arm = from_urdf(TWO_LINK_URDF, payload_frame="tip", payload=0.2)
    >>> arm.n, arm.joint_types, arm.parameter_names[-10]
    (2, ('continuous', 'continuous'), 'payload.m')
    """
    if not isinstance(path, (str, Path)) and not hasattr(path, "__fspath__"):
        raise TypeError(f"from_urdf: path = {path!r} is invalid: must be the path of a URDF file")
    path = Path(path)
    where = f"from_urdf: {path}"
    if not path.is_file():
        raise ValueError(f"{where}: path is invalid: no such file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"{where}: malformed XML: {exc}") from None
    if root.tag != "robot":
        raise ValueError(f"{where}: root element <{root.tag}> is invalid: a URDF's root must be <robot>")
    _check_elements(root, where)
    try:
        import pinocchio as pin
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("tvsmc.plants.urdf.from_urdf needs Pinocchio: pip install \"tvsmc[urdf]\"") from exc
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise ValueError(f"{where}: Pinocchio could not build the model: {exc}") from None
    model = _lock(pin, model, lock_joints, where)
    return _tree_from_model(pin, model, path, where, payload_frame, payload, payload_com, payload_inertia)


def _attr_floats(el, attr: str, where: str, what: str, count: int, default=None):
    raw = el.get(attr)
    if raw is None:
        if default is None:
            raise ValueError(f"{where}: {what} has no attribute {attr!r}")
        return default
    try:
        vals = [float(x) for x in raw.split()]
    except ValueError:
        raise ValueError(f"{where}: {what} {attr} = {raw!r} is invalid: must be {count} number(s)") from None
    if len(vals) != count or not all(math.isfinite(x) for x in vals):
        raise ValueError(f"{where}: {what} {attr} = {raw!r} is invalid: must be {count} finite number(s)")
    return vals


def _check_elements(root, where: str) -> None:
    """Joint types, masses and inertias of the URDF, checked before Pinocchio reads it."""
    for joint in root.findall("joint"):  # not the <joint> of a <transmission>
        name, jtype = joint.get("name"), joint.get("type")
        if jtype not in _SUPPORTED:
            extra = " (a floating base is not supported: fix the root link to the world)" \
                if jtype == "floating" else ""
            raise ValueError(f"{where}: <joint name={name!r}> type = {jtype!r} is invalid{extra}: "
                             f"must be one of {list(_SUPPORTED)}")
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        what = f"<link name={link.get('name')!r}>"
        mass_el = inertial.find("mass")
        if mass_el is None:
            raise ValueError(f"{where}: {what} <inertial> has no <mass>")
        (mass,) = _attr_floats(mass_el, "value", where, f"{what} <mass>", 1)
        inertia_el = inertial.find("inertia")
        if inertia_el is None:
            raise ValueError(f"{where}: {what} <inertial> has no <inertia>")
        names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        v = {k: _attr_floats(inertia_el, k, where, f"{what} <inertia>", 1)[0] for k in names}
        if mass == 0 and not any(v.values()):
            continue  # a massless link (a frame): mass 0 and inertia 0, as UR5's ee_link
        if mass <= 0:
            raise ValueError(f"{where}: {what} <mass> value = {mass!r} is invalid: must be > 0 [kg] "
                             "(or 0 with a zero <inertia> for a massless link)")
        I = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
        lo = np.linalg.eigvalsh(I).min()
        if lo <= 0:
            shown = " ".join(f"{k}={v[k]!r}" for k in names)
            raise ValueError(f"{where}: {what} <inertia> {shown} is invalid: must be positive definite "
                             f"(smallest eigenvalue {lo:.6g})")


def _lock(pin, model, lock_joints, where: str):
    if not lock_joints:
        return model
    items = lock_joints.items() if isinstance(lock_joints, dict) else ((name, 0.0) for name in lock_joints)
    q_ref = pin.neutral(model)
    ids = []
    for name, value in items:
        if not model.existJointName(name):
            raise ValueError(f"{where}: lock_joints names joint {name!r}, which the model does not have; joints: "
                             f"{list(model.names)[1:]}")
        jid = model.getJointId(name)
        jm = model.joints[jid]
        if jm.nq != 1:
            raise ValueError(f"{where}: lock_joints: joint {name!r} ({jm.shortname()}) cannot be locked at a value")
        q_ref[jm.idx_q] = float(value)
        ids.append(jid)
    return pin.buildReducedModel(model, ids, q_ref)


def _tree_from_model(pin, model, path, where, payload_frame, payload, payload_com, payload_inertia) -> RigidTree:
    if model.njoints < 2:
        raise ValueError(f"{where}: the model has no moving joint")
    joint_names, body_names, parents, types, axes, Rs, ps, params = [], [], [], [], [], [], [], []
    tau_max, qd_max = [], []
    # the first body frame of each joint names its body
    body_of = {}
    neutral = model.createData()
    pin.forwardKinematics(model, neutral, pin.neutral(model), np.zeros(model.nv))
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint not in body_of:
            body_of[f.parentJoint] = f.name
    for j in range(1, model.njoints):
        jm = model.joints[j]
        short = jm.shortname()
        name = model.names[j]
        if short == "JointModelFreeFlyer":
            raise ValueError(f"{where}: <joint name={name!r}> is a floating base (free flyer): not supported")
        if short not in _PIN_TYPES:
            raise ValueError(f"{where}: <joint name={name!r}> Pinocchio type {short!r} is invalid: must be "
                             f"revolute, continuous or prismatic")
        types.append(_PIN_TYPES[short])
        # the joint's motion subspace, Pinocchio order [linear; angular], in the joint frame
        S = np.asarray(neutral.joints[j].S).ravel()
        axes.append(S[:3] if types[-1] == "prismatic" else S[3:])
        M = model.jointPlacements[j]
        Rs.append(np.array(M.rotation))
        ps.append(np.array(M.translation))
        parents.append(model.parents[j] - 1)
        params.append(np.array(model.inertias[j].toDynamicParameters()))
        joint_names.append(name)
        body_names.append(body_of.get(j, name))
        iv = jm.idx_v
        eff, vel = float(model.effortLimit[iv]), float(model.velocityLimit[iv])
        tau_max.append(eff if eff > 0 and math.isfinite(eff) else math.inf)
        qd_max.append(vel if vel > 0 and math.isfinite(vel) else math.inf)
    if payload_frame is None:
        pbody, pname, pR, pp = len(joint_names) - 1, model.names[model.njoints - 1], np.eye(3), np.zeros(3)
    else:
        if not model.existFrame(payload_frame):
            names = sorted({f.name for f in model.frames})
            raise ValueError(f"{where}: payload_frame = {payload_frame!r} is invalid: no such frame; frames: {names}")
        f = model.frames[model.getFrameId(payload_frame)]
        if f.parentJoint == 0:
            raise ValueError(f"{where}: payload_frame = {payload_frame!r} is invalid: it is fixed to the base")
        pbody, pname = f.parentJoint - 1, payload_frame
        pR, pp = np.array(f.placement.rotation), np.array(f.placement.translation)
    return RigidTree(joint_names=tuple(joint_names), body_names=tuple(body_names), parent=tuple(parents),
                     joint_types=tuple(types), axes=np.array(axes, dtype=float), placement_R=np.array(Rs),
                     placement_p=np.array(ps), body_parameters=np.array(params),
                     gravity=np.array(model.gravity.linear), payload_body=pbody, payload_frame=pname,
                     payload_R=pR, payload_p=pp, payload=payload, payload_com=payload_com,
                     payload_inertia=np.zeros((3, 3)) if payload_inertia is None else payload_inertia,
                     torque_limit=np.array(tau_max), velocity_limit=np.array(qd_max), source=str(path))


def robot_urdf(name: str, where: str = "plant.robot") -> Path:
    """Path of a URDF shipped by the example-robot-data package (``ur5``, ``panda``, ...)."""
    from importlib import metadata

    try:
        files = metadata.files("example-robot-data") or []
    except metadata.PackageNotFoundError:
        raise ValueError(f"{where} = {name!r} needs the example-robot-data package: pip install example-robot-data") from None
    urdfs = {Path(str(f)).stem: f for f in files if str(f).endswith(".urdf")}
    preferred = {"ur5": "ur5_robot", "ur3": "ur3_robot", "ur10": "ur10_robot", "panda": "panda"}
    stem = preferred.get(name, name)
    if stem not in urdfs:
        arms = sorted(k for k in urdfs if k in preferred.values() or k.startswith(("ur", "panda", "kinova", "z1")))
        raise ValueError(f"{where} = {name!r} is invalid: must name a URDF of example-robot-data, e.g. "
                         f"{', '.join(arms[:12])}")
    return Path(urdfs[stem].locate())


def from_config(values: dict, *, base_dir=None, where: str = "plant") -> RigidTree:
    """The tree of a validated ``[plant] type = "urdf"`` table: ``urdf`` (relative to ``base_dir``,
    the scenario file's folder) or ``robot``, ``payload_frame``, ``payload``."""
    urdf, robot = values.get("urdf"), values.get("robot")
    if (urdf is None) == (robot is None):
        raise ValueError(f"{where}.urdf, {where}.robot: give exactly one of {where}.urdf (a file) and {where}.robot "
                         "(a robot of example-robot-data) for plant.type = 'urdf'")
    if urdf is not None:
        path = Path(urdf)
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        if not path.is_file():
            raise ValueError(f"{where}.urdf = {urdf!r} is invalid: must name an existing URDF file (looked for {path})")
    else:
        path = robot_urdf(robot, f"{where}.robot")
    kwargs = {"payload": values.get("payload", 0.0)}
    if values.get("payload_frame") is not None:
        kwargs["payload_frame"] = values["payload_frame"]
    try:
        return from_urdf(path, **kwargs)
    except ImportError:
        raise ValueError(f"{where}.type = 'urdf' needs Pinocchio: pip install \"tvsmc[urdf]\"") from None


def config_keys() -> dict:
    """The keys of ``[plant] type = "urdf"`` (the tree itself comes from the file)."""
    return {"urdf": Key("str", None, "path of the URDF file (relative to the scenario file's folder)"),
            "robot": Key("str", None, "a robot shipped by the example-robot-data package instead of a file "
                         "(e.g. 'ur5', 'panda'); give urdf or robot"),
            "payload_frame": Key("str", None, "frame of the URDF at which the point payload sits (default: the "
                                 "last link of the chain)"),
            "payload": Key("float", 0.0, "true point payload at payload_frame (the plant's; the model's is "
                           "controller.model_payload)", "kg", lo=0)}


register("plant", "urdf", model=RigidTreeModel, config=(config_keys, from_config), **KERNELS)(RigidTree)
