"""The scene's target objects inside a compiled model: their state slices, geoms and recoverability."""

from __future__ import annotations

import mujoco
import numpy as np

from core.kitchen import layout, scene
from core.kitchen.oracle import pan_hooked


def subtree_bodies(model: mujoco.MjModel, root: int) -> set[int]:
    """Body ``root`` and every body below it."""
    bodies = {root}
    for body in range(root + 1, model.nbody):
        if model.body_parentid[body] in bodies:
            bodies.add(body)
    return bodies


class SceneObjects:
    """Index bookkeeping for one kitchen's three objects: ``object_state`` layout, masks, interventions."""

    def __init__(self, model: mujoco.MjModel, kitchen: str):
        self.model = model
        self.kitchen = kitchen
        self.labels = layout.KITCHENS[kitchen]
        self.layouts = [layout.OBJECTS[label] for label in self.labels]
        self.qpos_slices: list[slice] = []
        self.dof_slices: list[slice] = []
        self.geoms: dict[str, np.ndarray] = {}
        self.contact_geoms: dict[str, np.ndarray] = {}  # every geom, collision-only ones included (group 4 doors)
        self.prior_geoms: dict[str, np.ndarray] = {}
        for item in self.layouts:
            joint = model.joint(item.joint)
            width = item.state_size
            self.qpos_slices.append(slice(int(joint.qposadr[0]), int(joint.qposadr[0]) + width))
            dof_width = 6 if item.kind == "free" else 1
            self.dof_slices.append(slice(int(joint.dofadr[0]), int(joint.dofadr[0]) + dof_width))
            bodies = subtree_bodies(model, model.body(item.body).id)
            geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies and model.geom_group[g] < 3]
            self.geoms[item.label] = np.array(geoms)
            self.contact_geoms[item.label] = np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies])
            parts = [g for g in geoms if model.geom(g).name in item.prior_geoms]
            assert parts, f"{item.label}: no geoms named {item.prior_geoms}"
            self.prior_geoms[item.label] = np.array(parts)
        robot_bodies = subtree_bodies(model, model.body(scene.ROBOT_ROOT).id)
        self.robot_geoms = np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] in robot_bodies])
        self._robot_set = set(self.robot_geoms.tolist())
        self.state_size = sum(item.state_size for item in self.layouts)

    def object_state(self, data: mujoco.MjData) -> np.ndarray:
        """(K,) float32: door angles and panel positions, and position + quaternion of free bodies."""
        return np.concatenate([data.qpos[s] for s in self.qpos_slices]).astype(np.float32)

    def split(self, object_state: np.ndarray) -> dict[str, np.ndarray]:
        """Per-label views of an ``object_state`` vector."""
        assert object_state.shape == (self.state_size,), (object_state.shape, self.state_size)
        parts, start = {}, 0
        for item in self.layouts:
            parts[item.label] = object_state[start:start + item.state_size]
            start += item.state_size
        return parts

    def motion(self, label: str, start: np.ndarray, now: np.ndarray) -> float:
        """How far one object's state (``split``'s part) moved from ``start`` (``layout.motion``)."""
        return layout.motion(label, start, now)

    def max_motion(self, label: str, object_states: np.ndarray) -> float:
        """The largest ``motion`` of ``label`` over a trajectory's (T+1, K) object states from its first."""
        return layout.object_motions(self.kitchen, object_states)[label]

    def in_contact(self, data: mujoco.MjData, label: str) -> bool:
        """Whether a robot geom touches one of the object's geoms now."""
        contacts = data.contact[:data.ncon]
        robot, target = self._robot_set, set(self.contact_geoms[label].tolist())
        return any((int(a) in robot and int(b) in target) or (int(b) in robot and int(a) in target)
                   for a, b in zip(contacts.geom1, contacts.geom2, strict=True))

    def restore(self, data: mujoco.MjData, label: str, initial_qpos: np.ndarray) -> None:
        """Put one object back where the scene started it, at rest."""
        index = self.labels.index(label)
        data.qpos[self.qpos_slices[index]] = initial_qpos[self.qpos_slices[index]]
        data.qvel[self.dof_slices[index]] = 0.0

    def needs_intervention(self, data: mujoco.MjData, label: str) -> bool:
        """True when the object is where the arm cannot bring it back from (the paper's human resets):
        a free body on the floor, off its stove or counter, out of reach, the pot pushed past the
        workspace's edge, or the pan off its peg."""
        index = self.labels.index(label)
        values = data.qpos[self.qpos_slices[index]]
        if not np.all(np.isfinite(values)):
            return True
        item = self.layouts[index]
        if item.kind != "free":
            return False
        position = values[:3]
        reach_low = layout.WORKSPACE_LOW - np.array([0.1, 0.1, 0.0])
        reach_high = layout.WORKSPACE_HIGH + np.array([0.1, 0.1, 0.2])
        if position[2] < layout.STOVE_TOP_Z - 0.08 or np.any(position[:2] < reach_low[:2]) or np.any(
                position[:2] > reach_high[:2]) or position[2] > reach_high[2]:
            return True
        if label == "pot" and (np.any(position[:2] < layout.WORKSPACE_LOW[:2])
                               or np.any(position[:2] > layout.WORKSPACE_HIGH[:2])):
            # Too wide for the gripper (15 cm across, 8 cm opening), so only pushes move it, and pushing
            # it back needs the hand beyond it: past the workspace's edge, the arm can only push it further.
            return True
        if label == "pan":
            return not pan_hooked(values)
        return False
