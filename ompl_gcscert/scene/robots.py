"""URDF text for the robots our scenes generate in code, and name-prefixing of existing URDF/SRDF.

Generated robots keep the scene files small: a disc that translates in the plane
(``floorplan2d``), a flying body that translates in space (``aerial``) and a planar k-link arm
(``klink``). Prefixing lets several copies of one robot
live in one pinocchio model (``bimanual_shelf``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from typing import Any


def _fmt(v: float) -> str:
    return repr(float(v))


def disc_robot_urdf(params: Mapping[str, Any]) -> str:
    """URDF of a disc of ``radius`` (m) translating in x, y within ``x`` and ``y`` limits (m)."""
    radius = float(params.get("radius", 0.2))
    height = float(params.get("height", 0.1))
    xlo, xhi = (float(v) for v in params.get("x", [0.0, 10.0]))
    ylo, yhi = (float(v) for v in params.get("y", [0.0, 10.0]))
    if radius <= 0 or height <= 0 or xlo >= xhi or ylo >= yhi:
        raise ValueError("disc robot: radius, height must be > 0 and x, y limits increasing")
    return f"""<?xml version="1.0"?>
<robot name="disc">
  <link name="world"/>
  <link name="slider_x"/>
  <link name="disc">
    <collision><geometry><cylinder radius="{_fmt(radius)}" length="{_fmt(height)}"/></geometry></collision>
  </link>
  <joint name="x" type="prismatic">
    <parent link="world"/><child link="slider_x"/><axis xyz="1 0 0"/>
    <limit lower="{_fmt(xlo)}" upper="{_fmt(xhi)}" effort="1" velocity="1"/>
  </joint>
  <joint name="y" type="prismatic">
    <parent link="slider_x"/><child link="disc"/><axis xyz="0 1 0"/>
    <limit lower="{_fmt(ylo)}" upper="{_fmt(yhi)}" effort="1" velocity="1"/>
  </joint>
</robot>
"""


def flyer_robot_urdf(params: Mapping[str, Any]) -> str:
    """URDF of a body translating in x, y, z (three prismatic joints) within ``x``, ``y``, ``z`` (m).

    The body is a sphere of ``radius`` (m; ``shape = "sphere"``, the default) or a box of ``size``
    (three edge lengths in m; ``shape = "box"``), axis-aligned: translation only, so the
    configuration space is the workspace.
    """
    shape = str(params.get("shape", "sphere"))
    xlo, xhi = (float(v) for v in params.get("x", [0.0, 10.0]))
    ylo, yhi = (float(v) for v in params.get("y", [0.0, 10.0]))
    zlo, zhi = (float(v) for v in params.get("z", [0.0, 10.0]))
    if xlo >= xhi or ylo >= yhi or zlo >= zhi:
        raise ValueError("flyer robot: x, y, z limits must be increasing")
    if shape == "sphere":
        radius = float(params.get("radius", 0.25))
        if not radius > 0:
            raise ValueError("flyer robot: radius must be > 0")
        body = f'<sphere radius="{_fmt(radius)}"/>'
    elif shape == "box":
        size = [float(v) for v in params.get("size", [0.5, 0.5, 0.2])]
        if len(size) != 3 or min(size) <= 0:
            raise ValueError("flyer robot: size must be three lengths > 0")
        body = f'<box size="{" ".join(_fmt(v) for v in size)}"/>'
    else:
        raise ValueError(f"flyer robot: shape must be 'sphere' or 'box', got {shape!r}")
    joints = []
    for name, axis, parent, child, lo, hi in (
        ("x", "1 0 0", "world", "slider_x", xlo, xhi),
        ("y", "0 1 0", "slider_x", "slider_y", ylo, yhi),
        ("z", "0 0 1", "slider_y", "flyer", zlo, zhi),
    ):
        joints.append(
            f'  <joint name="{name}" type="prismatic">\n'
            f'    <parent link="{parent}"/><child link="{child}"/><axis xyz="{axis}"/>\n'
            f'    <limit lower="{_fmt(lo)}" upper="{_fmt(hi)}" effort="1" velocity="1"/>\n'
            "  </joint>"
        )
    return (
        '<?xml version="1.0"?>\n<robot name="flyer">\n  <link name="world"/>\n'
        '  <link name="slider_x"/>\n  <link name="slider_y"/>\n'
        f'  <link name="flyer">\n    <collision><geometry>{body}</geometry></collision>\n  </link>\n'
        + "\n".join(joints)
        + "\n</robot>\n"
    )


def planar_arm_urdf(params: Mapping[str, Any]) -> str:
    """URDF of a planar arm of ``links`` revolute joints about z, total length ``total_length`` (m).

    Each link is a box of length ``total_length / links``, width ``width`` (m); joint limits are
    ``limit`` rad for the first joint and ``bend_limit`` rad for the others.
    """
    k = int(params.get("links", 7))
    if not 1 <= k <= 32:
        raise ValueError(f"planar arm: links must be in 1..32, got {k}")
    total = float(params.get("total_length", 1.0))
    width = float(params.get("width", 0.04))
    limit = float(params.get("limit", 3.14159))
    bend = float(params.get("bend_limit", 2.6))
    seg = total / k
    parts = ['<?xml version="1.0"?>', f'<robot name="klink{k}">', '  <link name="base"/>']
    parent = "base"
    for i in range(k):
        lim = limit if i == 0 else bend
        origin = "0 0 0" if i == 0 else f"{_fmt(seg)} 0 0"
        # links shortened by the width at the joint end so neighbours do not overlap at rest
        box_len = max(seg - width, 0.5 * seg)
        parts.append(
            f'  <link name="link{i + 1}"><collision><origin xyz="{_fmt(seg / 2)} 0 0"/>'
            f'<geometry><box size="{_fmt(box_len)} {_fmt(width)} {_fmt(width)}"/></geometry>'
            "</collision></link>"
        )
        parts.append(
            f'  <joint name="joint{i + 1}" type="revolute"><parent link="{parent}"/>'
            f'<child link="link{i + 1}"/><origin xyz="{origin}"/><axis xyz="0 0 1"/>'
            f'<limit lower="{_fmt(-lim)}" upper="{_fmt(lim)}" effort="1" velocity="1"/></joint>'
        )
        parent = f"link{i + 1}"
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


GENERATORS = {"disc": disc_robot_urdf, "flyer": flyer_robot_urdf, "planar_arm": planar_arm_urdf}


def prefix_urdf(urdf_text: str, prefix: str) -> ET.Element:
    """Parse URDF text and prefix every link and joint name (and their references) by ``prefix``."""
    root = ET.fromstring(urdf_text)
    if not prefix:
        return root
    for link in root.iter("link"):
        link.set("name", prefix + link.get("name", ""))
    for joint in root.iter("joint"):
        joint.set("name", prefix + joint.get("name", ""))
        for tag in ("parent", "child"):
            el = joint.find(tag)
            if el is not None:
                el.set("link", prefix + el.get("link", ""))
        mimic = joint.find("mimic")
        if mimic is not None:
            mimic.set("joint", prefix + mimic.get("joint", ""))
    for tr in root.findall("transmission"):
        root.remove(tr)
    return root


def prefix_srdf(srdf_text: str, prefix: str) -> str:
    """Return SRDF text whose disabled-collision link names carry ``prefix``."""
    root = ET.fromstring(srdf_text)
    for el in root.iter("disable_collisions"):
        el.set("link1", prefix + el.get("link1", ""))
        el.set("link2", prefix + el.get("link2", ""))
    for el in list(root):
        if el.tag != "disable_collisions":
            root.remove(el)
    return ET.tostring(root, encoding="unicode")


def combine_urdfs(robots: list[tuple[ET.Element, str, tuple[float, ...], tuple[float, ...]]]) -> str:
    """One URDF with a ``world`` root holding each (prefixed) robot at its base pose.

    ``robots`` holds ``(root, root_link_name, xyz, rpy)`` per robot. A robot whose own root link
    is called ``world`` (UR's and the generated URDFs) merges it with ours at the identity pose;
    at any other base pose it keeps it as ``robot<n>_world``, mounted like any other root.
    """
    out = ET.Element("robot", {"name": "scene"})
    ET.SubElement(out, "link", {"name": "world"})
    for n, (root, root_link, xyz, rpy) in enumerate(robots):
        merge = root_link == "world" and not any(xyz) and not any(rpy)
        if root_link == "world" and not merge:
            root_link = f"robot{n}_world"
            rename_link(root, "world", root_link)
        for el in root:
            if el.tag in ("link", "joint", "material"):
                if merge and el.tag == "link" and el.get("name") == "world":
                    continue  # the robot's own world link is ours
                out.append(el)
        if merge:
            continue
        j = ET.SubElement(out, "joint", {"name": f"base_mount_{n}", "type": "fixed"})
        ET.SubElement(j, "parent", {"link": "world"})
        ET.SubElement(j, "child", {"link": root_link})
        ET.SubElement(
            j,
            "origin",
            {"xyz": " ".join(_fmt(v) for v in xyz), "rpy": " ".join(_fmt(v) for v in rpy)},
        )
    return ET.tostring(out, encoding="unicode")


def rename_link(root: ET.Element, old: str, new: str) -> None:
    """Rename link ``old`` to ``new`` in a parsed URDF, and every joint's reference to it."""
    for link in root.iter("link"):
        if link.get("name") == old:
            link.set("name", new)
    for joint in root.iter("joint"):
        for tag in ("parent", "child"):
            el = joint.find(tag)
            if el is not None and el.get("link") == old:
                el.set("link", new)


def root_link(root: ET.Element) -> str:
    """Name of the URDF's root link (the one that is nobody's child)."""
    links = [el.get("name") for el in root.iter("link")]
    children = {j.find("child").get("link") for j in root.iter("joint") if j.find("child") is not None}
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise ValueError(f"URDF must have exactly one root link, found {roots}")
    return roots[0]
