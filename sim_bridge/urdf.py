"""The robot's URDF, made from the compiled MuJoCo model (sim_bridge/model), so the two never disagree:
what the bridges publish on ``/robot_description`` for RViz, Foxglove and robot_state_publisher.

Each MuJoCo body is a link with its mass, centre of mass and principal inertia (``body_ipos``,
``body_iquat``, ``body_inertia``) and its geoms as visuals (box, sphere, capsule drawn as a cylinder).
Each MuJoCo joint is a URDF joint: a hinge ``revolute`` (``continuous`` when unlimited), a slide
``prismatic``. A body with several joints (the torso: the boom's ``boom_x``, ``boom_z`` and ``boom_pitch``)
gets a massless link between each two, named ``<body>__<joint>``. The boom's slides are unlimited in the
model; a URDF prismatic joint needs limits, so they get +-BOOM_LIMIT_M. The world's own geoms (floor,
stairs) are the scene, not the robot: left out.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

__all__ = ["BOOM_LIMIT_M", "from_model"]

BOOM_LIMIT_M = 100.0  # the limits written for an unlimited slide (the boom's x and z)
_JOINT_TYPE = {int(mujoco.mjtJoint.mjJNT_HINGE): "revolute", int(mujoco.mjtJoint.mjJNT_SLIDE): "prismatic"}


def _name(model, kind, i: int) -> str:
    return mujoco.mj_id2name(model, kind, i) or f"{kind.name.removeprefix('mjOBJ_').lower()}_{i}"


def _fmt(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def _rpy(quat) -> list[float]:
    """A MuJoCo quaternion (w, x, y, z) as URDF roll, pitch, yaw (fixed axes x, y, z)."""
    w, x, y, z = (float(q) for q in quat)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return [roll, pitch, yaw]


def _origin(parent: ET.Element, pos, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", xyz=_fmt(pos), rpy=_fmt(_rpy(quat)))


def _visual(link: ET.Element, model, g: int) -> None:
    kind, size, geom = int(model.geom_type[g]), model.geom_size[g], mujoco.mjtGeom
    if kind == int(geom.mjGEOM_BOX):
        shape = ("box", {"size": _fmt(2 * size)})
    elif kind == int(geom.mjGEOM_SPHERE):
        shape = ("sphere", {"radius": _fmt(size[:1])})
    elif kind in (int(geom.mjGEOM_CAPSULE), int(geom.mjGEOM_CYLINDER)):
        shape = ("cylinder", {"radius": _fmt(size[:1]), "length": _fmt([2 * size[1]])})
    else:  # a plane or a mesh: not part of this robot
        return
    visual = ET.SubElement(link, "visual")
    _origin(visual, model.geom_pos[g], model.geom_quat[g])
    ET.SubElement(ET.SubElement(visual, "geometry"), shape[0], **shape[1])


def from_model(model, name: str = "intermittent_walker") -> str:
    """The URDF (XML text) of every body of ``model`` but the world."""
    robot = ET.Element("robot", name=name)
    ET.SubElement(robot, "link", name="world")
    body_name = ["world"] + [_name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(1, model.nbody)]
    for b in range(1, model.nbody):
        joints = [j for j in range(model.njnt) if model.jnt_bodyid[j] == b]
        for j in joints:
            if np.any(model.jnt_pos[j]):
                raise ValueError(f"joint {_name(model, mujoco.mjtObj.mjOBJ_JOINT, j)}: an axis off its "
                                 "body's origin has no URDF form here")
        parent = body_name[model.body_parentid[b]]
        chain = [(parent, None)] + [(f"{body_name[b]}__{_name(model, mujoco.mjtObj.mjOBJ_JOINT, j)}", j)
                                    for j in joints[:-1]]
        for frame, _ in chain[1:]:
            ET.SubElement(robot, "link", name=frame)  # massless: between two joints of one body
        link = ET.SubElement(robot, "link", name=body_name[b])
        inertial = ET.SubElement(link, "inertial")
        _origin(inertial, model.body_ipos[b], model.body_iquat[b])
        ET.SubElement(inertial, "mass", value=_fmt([model.body_mass[b]]))
        ixx, iyy, izz = model.body_inertia[b]
        ET.SubElement(inertial, "inertia", ixx=_fmt([ixx]), ixy="0", ixz="0", iyy=_fmt([iyy]), iyz="0",
                      izz=_fmt([izz]))
        for g in range(model.ngeom):
            if model.geom_bodyid[g] == b:
                _visual(link, model, g)
        children = [frame for frame, _ in chain[1:]] + [body_name[b]]
        if not joints:
            joint = ET.SubElement(robot, "joint", name=f"{body_name[b]}_fixed", type="fixed")
            ET.SubElement(joint, "parent", link=parent)
            ET.SubElement(joint, "child", link=body_name[b])
            _origin(joint, model.body_pos[b], model.body_quat[b])
            continue
        for k, j in enumerate(joints):
            kind = _JOINT_TYPE.get(int(model.jnt_type[j]))
            jname = _name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
            if kind is None:
                raise ValueError(f"joint {jname}: a ball or free joint has no URDF form here")
            limited = bool(model.jnt_limited[j])
            if kind == "revolute" and not limited:
                kind = "continuous"
            joint = ET.SubElement(robot, "joint", name=jname, type=kind)
            ET.SubElement(joint, "parent", link=chain[k][0])
            ET.SubElement(joint, "child", link=children[k])
            if k == 0:  # the body's frame in its parent; its other joints turn about the same origin
                _origin(joint, model.body_pos[b], model.body_quat[b])
            else:
                _origin(joint, (0.0, 0.0, 0.0))
            ET.SubElement(joint, "axis", xyz=_fmt(model.jnt_axis[j]))
            if kind != "continuous":
                lo, hi = model.jnt_range[j] if limited else (-BOOM_LIMIT_M, BOOM_LIMIT_M)
                act = [a for a in range(model.nu) if model.actuator_trnid[a, 0] == j]
                # the motor's force limit (a hip's torque); 0: none given (the legs' position servos)
                effort = max(abs(v) for v in model.actuator_forcerange[act[0]]) if act else 0.0
                ET.SubElement(joint, "limit", lower=_fmt([lo]), upper=_fmt([hi]), effort=_fmt([effort]),
                              velocity="0")
    ET.indent(robot)
    return ET.tostring(robot, encoding="unicode", xml_declaration=True)
