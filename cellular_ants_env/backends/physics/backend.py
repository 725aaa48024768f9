"""The physics backend: the CA simulation with e-puck bodies in pymunk and simulated sensors.

The CA world stays the single source of truth that observations are built from; the
physics decides where the bodies really are and what the sensors read. One env step:

1. each active robot's Moore move becomes a target point (the centre of that neighbour
   cell; a robot that stays, or whose move is 0, holds the centre of its cell);
2. moving obstacles due to advance do so unless their next cells come within
   ``body_gap_mm`` of a robot's body (now or at its target); they glide there as kinematic
   bodies during the step;
3. ``substeps`` physics steps of ``dt`` run the go-to-point drive
   (:mod:`~cellular_ants_env.backends.physics.drive`); every robot's cell is then the cell under its
   centre (a blocked robot simply stays where it was stopped). The cells a centre crossed
   get pheromone, as the cells a robot leaves do on the grid;
4. the CA world commits the moves (arrivals, slot swaps), releases due robots whose start
   is clear of bodies, and the observations are built with the obstacle, robot and
   pheromone channels taken from the sensors (:mod:`~cellular_ants_env.backends.physics.sensors`).

Only one environment per backend (``B = 1``): physics does not batch.
"""

from __future__ import annotations

import time
from typing import Any, ClassVar, Final

import numpy as np
import numpy.typing as npt
import pymunk

from cellular_ants_env.backends import StepResult
from cellular_ants_env.backends.base import CABackend
from cellular_ants_env.backends.physics.arena import CAT_ROBOT, Arena
from cellular_ants_env.backends.physics.drive import drive_commands
from cellular_ants_env.backends.physics.embodiment import MAX_THRESHOLD_MM, resolve_cell_mm, static_geometry
from cellular_ants_env.backends.physics.epuck import IR_RANGE, RADIUS
from cellular_ants_env.backends.physics.render import render_bodies
from cellular_ants_env.backends.physics.sensors import (
    NEIGHBOURS,
    cast_rays,
    ground_levels,
    ir_readings,
    ray_angles,
    sense_cells,
)
from cellular_ants_env.backends.scoring import EPISODE_METRICS
from cellular_ants_env.config import EnvConfig, PhysicsOptions
from cellular_ants_env.core.observe import SensedCells
from cellular_ants_env.core.scenario import Scenario
from cellular_ants_env.core.world import MOVER, WALL, StepOutcome
from cellular_ants_env.types import ACTION_OF_MOORE, ACTIVE, MOORE, MOVES, WAITING, moore_index

FloatArr = npt.NDArray[np.float64]
IntArr = npt.NDArray[np.int64]
BoolArr = npt.NDArray[np.bool_]

#: Metrics the physics backend adds to ``EPISODE_METRICS``.
PHYSICS_METRICS: Final[tuple[str, ...]] = (
    "obstacle_contacts",
    "robot_contacts",
    "sim_seconds",
    "path_length_mm",
    "sensor_error_rate",
    "ir_error_rate",
    "ground_error_rate",
    "cell_mm",
)


class PhysicsBackend(CABackend):
    """One environment on e-puck bodies (see the module docstring)."""

    name: ClassVar[str] = "physics"
    batched: ClassVar[bool] = False
    metric_names: tuple[str, ...] = EPISODE_METRICS + PHYSICS_METRICS
    #: ``pose``: (x mm, y mm, angle) of the body, (-1, -1, 0) while waiting; ``true_cells``: the Moore
    #: states the sensors should have read (0 free, 1 obstacle, 2 robot).
    info_keys: tuple[str, ...] = ("pose", "true_cells")

    def __init__(self, scenarios: list[Scenario], config: EnvConfig) -> None:
        if len(scenarios) != 1:
            raise ValueError(f"the physics backend runs one environment at a time, got {len(scenarios)} scenarios")
        super().__init__(scenarios, config)
        #: the backend's options (``config.options``)
        self.options = config.options_of(PhysicsOptions)
        self.noise_rng = np.random.default_rng(0)
        #: wall-clock seconds spent in the drive and physics substeps, the sensors, and the
        #: ground truth of the sensor error rate (for benchmarks; never reset by ``reset``)
        self.seconds = {"physics": 0.0, "sensors": 0.0, "truth": 0.0}
        self._start()

    def __getstate__(self) -> dict[str, Any]:
        raise TypeError(
            "an env on the physics backend cannot be pickled or deep-copied (its pymunk space holds C data); "
            "make a new env with the same arguments and reset it with the same seed instead"
        )

    # ------------------------------------------------------------------ reset
    def reseed(self, rng: np.random.Generator) -> None:
        """The sensor noise of the next episodes: a generator seeded from one draw of ``rng``."""
        self.noise_rng = np.random.default_rng(rng.integers(2**63))

    def reset(self, scenarios: list[Scenario]) -> npt.NDArray[np.float32]:
        self.world.reset(scenarios)
        self.scoring.start()
        self._start()
        return self._observe()

    def reset_envs(self, envs: list[int], scenarios: list[Scenario]) -> npt.NDArray[np.float32]:
        if envs != [0]:
            raise ValueError("the physics backend has one environment: reset_envs([0], [scenario])")
        return self.reset(scenarios)

    def _start(self) -> None:
        """A fresh arena for the world's scenario, and the episode's physics metrics."""
        world, pc = self.world, self.options
        scenario = world.scenarios[0]
        self.cell = resolve_cell_mm(scenario, pc)
        self.substeps = pc.substeps(self.cell)
        self.step_seconds = pc.seconds_per_step(self.cell)
        self.dt = self.step_seconds / self.substeps
        self.control_every = max(1, round(pc.control_period / self.dt))
        self.obstacle_mm = pc.ir_threshold_mm or min(self.cell, MAX_THRESHOLD_MM)
        self.robot_mm = pc.robot_threshold_mm or min(2 * self.cell, MAX_THRESHOLD_MM)
        movers = []
        for track, cells in scenario.moving_tracks:  # each shape's footprint at its start position
            footprint = np.zeros((scenario.height, scenario.width), dtype=bool)
            footprint[cells[0, :, 0], cells[0, :, 1]] = True
            movers.append((track, footprint))
        boxes, self.ellipses = static_geometry(scenario, self.cell)
        self.arena = Arena(boxes, movers, world.n_robots, self.cell, self.ellipses, drive=pc.drive)
        frame = np.ones((world.padded_height, world.padded_width), dtype=bool)
        frame[1:-1, 1:-1] = boxes
        self._boxes = frame.reshape(-1)  # (Hp * Wp,) cells the IR rays meet as boxes
        self.arena.settle_movers(world.movers.phase[0])
        self.sim_seconds = 0.0
        self.obstacle_contacts = np.zeros(world.n_robots, dtype=np.int64)
        self.robot_contacts = 0
        self._last_xy = np.zeros((world.n_robots, 2))  # where each body's path was last measured
        self._pose: FloatArr = np.zeros((0, 6))  # the bodies' last read state (see Arena.read)
        self.sensor_errors = np.zeros(2, dtype=np.int64)  # IR cells, ground cells
        self.sensor_checked = np.zeros(2, dtype=np.int64)
        self.true_cells: IntArr = np.zeros((world.n_robots, 9), dtype=np.int64)
        self._add_released()

    def _centre(self, cells: IntArr) -> FloatArr:
        """Centres (x, y) in mm of ``(K, 2)`` (row, col) cells."""
        return (cells[:, ::-1].astype(np.float64) + 0.5) * self.cell

    def _add_released(self) -> None:
        """Bodies for robots released since the last call, on their starts, facing their nests."""
        world, arena = self.world, self.arena
        new = np.flatnonzero((world.status[0] != WAITING) & ~arena.in_space)
        if len(new):
            delta = world.nest_rc[0, new] - world.start_rc[0, new]
            angles = np.arctan2(delta[:, 0], delta[:, 1]).astype(np.float64)
            centres = self._centre(world.robot_rc[0, new])
            arena.add_robots(new, centres, angles)
            self._last_xy[new] = centres

    # ------------------------------------------------------------------ step
    def step(self, actions: npt.NDArray[np.int64]) -> StepResult:
        world, arena = self.world, self.arena
        was_active = self.scoring.begin()
        active = world.status[0] == ACTIVE
        moving = active & (actions[0] != 0)
        target_cells = world.robot_rc[0] + np.where(moving[:, None], MOVES[actions[0]], 0)
        target = self._centre(target_cells)
        go, nxt = world.plan_movers(self._body_cells(target))
        phase = world.movers.phase.copy()
        if go.any() or len(arena.mover_bodies):
            arena.move_movers(phase[0], np.where(go, nxt, phase)[0], self.step_seconds)

        contacts_before = len(arena.contacts)
        started = time.perf_counter()
        visited, driven, travelled = self._drive(target, active)
        self.seconds["physics"] += time.perf_counter() - started
        arena.settle_movers(np.where(go, nxt, phase)[0])
        self.sim_seconds += self.step_seconds
        collided = np.zeros(world.n_robots, dtype=bool)
        for a, b in arena.contacts[contacts_before:]:
            collided[a] = True
            if b < 0:
                self.obstacle_contacts[a] += 1
            else:
                collided[b] = True
                self.robot_contacts += 1

        moved, entered, headings = self._new_cells(active)
        world.begin_step()
        arrived_now, swapped = world.move_robots(moved, entered, headings)
        world.mark_trail(visited)
        if go.any():
            world.apply_movers(go, nxt)
        world.release(self._starts_blocked())
        self._add_released()
        outcome = StepOutcome(driven, travelled / self.cell, collided[None, :], arrived_now, swapped)
        rewards, truncated, done = self.scoring.score(outcome, was_active)
        any_arrival = arrived_now is not self.world.no_arrival
        return StepResult(self._observe(), rewards, arrived_now, truncated, done, outcome.collided, None, any_arrival)

    def _drive(self, target: FloatArr, active: BoolArr) -> tuple[IntArr, IntArr, FloatArr]:
        """Run the substeps, the controller every ``control_every`` of them. Returns the flat
        padded cells the centres crossed ``(K,)``, the robots in the arena ``(R,)`` and the
        distance (mm) each of them travelled ``(R,)``, measured at every controller read."""
        arena = self.arena
        idx = arena.inside  # only the robots in the space are read and driven
        goal, driving = target[idx], active[idx]
        pose = self._pose[idx]
        last = self._last_xy[idx]  # where each path was last measured
        travelled = np.zeros(len(idx))
        seen = []
        for s in range(self.substeps):
            if s % self.control_every == 0:
                if s:
                    pose = arena.read_inside()
                    if not np.isfinite(pose).all():
                        self._read_checked(s)  # raises, naming the robot
                    travelled += np.hypot(pose[:, 0] - last[:, 0], pose[:, 1] - last[:, 1])
                    last = pose[:, :2]
                    if s % (2 * self.control_every) == 0:  # at most a few mm apart: every cell crossed
                        seen.append(self._flat_cells(pose[:, :2]))
                v, omega = drive_commands(pose, goal, driving)
                arena.drive_inside(np.cos(pose[:, 2]) * v, np.sin(pose[:, 2]) * v, omega)
            arena.step(self.dt)
        self._pose = self._read_checked(self.substeps)
        end = self._pose[idx, :2]
        travelled += np.hypot(end[:, 0] - last[:, 0], end[:, 1] - last[:, 1])
        self._last_xy[idx] = end
        visited = np.unique(np.concatenate(seen)) if seen else np.zeros(0, dtype=np.int64)
        return visited, idx, travelled

    def _read_checked(self, substep: int) -> FloatArr:
        """The bodies' state; a non-finite pose or velocity raises, naming the robot and step."""
        pose = self.arena.read()
        inside = self.arena.in_space
        broken = inside & ~np.isfinite(pose).all(axis=1)
        if broken.any():
            bad = int(np.flatnonzero(broken)[0])
            raise FloatingPointError(
                f"physics: robot_{bad} has a non-finite pose or velocity at step {int(self.world.t[0])}, "
                f"substep {substep}: {pose[bad].tolist()}"
            )
        return pose

    def _flat_cells(self, xy: FloatArr) -> IntArr:
        """Global flat padded cells under points ``(K, 2)`` (clipped to the grid)."""
        w = self.world
        col = np.minimum(np.maximum((xy[:, 0] // self.cell).astype(np.int64), 0), w.width - 1)
        row = np.minimum(np.maximum((xy[:, 1] // self.cell).astype(np.int64), 0), w.height - 1)
        return (row + 1) * w.padded_width + col + 1 + w.grid_base[0]

    def _new_cells(self, active: BoolArr) -> tuple[IntArr, IntArr, IntArr]:
        """Robots whose centre is on another cell now, that cell, and the move's direction."""
        world = self.world
        position = world.position[0]
        under = np.where(active, self._flat_cells(np.nan_to_num(self._pose[:, :2])), position)
        moved = np.flatnonzero(under != position)
        # a cell can hold one robot (bodies are wider than a cell, but a big cell could hold two centres)
        while len(moved):
            entered = under[moved]
            free = ~world.flags(WALL | MOVER, entered)
            others = np.setdiff1d(np.arange(len(position)), moved)
            taken = np.isin(entered, position[others])
            _, first = np.unique(entered, return_index=True)
            unique = np.zeros(len(moved), dtype=bool)
            unique[first] = True
            ok = free & ~taken & unique
            if ok.all():
                break
            under[moved[~ok]] = position[moved[~ok]]
            moved = moved[ok]
        old = world.robot_rc[0, moved]
        new = np.stack([under[moved] // world.padded_width - 1, under[moved] % world.padded_width - 1], axis=1)
        sign = np.sign(new - old)
        headings = ACTION_OF_MOORE[moore_index(sign)]
        return moved, under[moved], headings

    def _near_cells(self, points: FloatArr, reach: float) -> tuple[IntArr, BoolArr]:
        """Global flat cells ``(P, K)`` around each point and which of them (on the grid)
        have a square within ``reach`` mm of the point."""
        world, w = self.world, self.cell
        k = int(np.ceil(reach / w)) + 1
        span = np.arange(-k, k + 1)
        rows = (np.floor(points[:, 1] / w).astype(np.int64)[:, None] + span)[:, :, None]  # (P, S, 1)
        cols = (np.floor(points[:, 0] / w).astype(np.int64)[:, None] + span)[:, None, :]  # (P, 1, S)
        x, y = points[:, 0, None, None], points[:, 1, None, None]
        dx = np.maximum(np.maximum(cols * w - x, x - (cols + 1) * w), 0.0)  # to the cell's square
        dy = np.maximum(np.maximum(rows * w - y, y - (rows + 1) * w), 0.0)
        on_grid = (rows >= 0) & (rows < world.height) & (cols >= 0) & (cols < world.width)
        near = (dx**2 + dy**2 < reach**2) & on_grid
        flat = (rows + 1) * world.padded_width + cols + 1 + world.grid_base[0]
        p = len(points)
        return flat.reshape(p, -1), near.reshape(p, -1)

    def _body_cells(self, target: FloatArr) -> BoolArr:
        """``(C,)`` cells within ``body_gap_mm`` of a robot body now or at its target."""
        world = self.world
        blocked = np.zeros(world.cells_per_grid, dtype=bool)
        inside = self.arena.in_space
        if inside.any():
            centres = np.concatenate([self._pose[inside, :2], target[inside]])
            flat, near = self._near_cells(centres, RADIUS + self.options.body_gap_mm)
            blocked[flat[near]] = True
        return blocked

    def _starts_blocked(self) -> BoolArr:
        """``(1, N)`` waiting robots whose start is within reach of a body or a moving obstacle."""
        world = self.world
        waiting = world.status[0] == WAITING
        blocked = np.zeros((1, world.n_robots), dtype=bool)
        if not waiting.any():
            return blocked
        gap = self.options.body_gap_mm
        starts = self._centre(world.start_rc[0])
        pose, inside = self._pose, self.arena.in_space
        distance = np.hypot(starts[:, None, 0] - pose[None, :, 0], starts[:, None, 1] - pose[None, :, 1])
        near_body = ((distance < 2 * RADIUS + gap) & inside[None, :]).any(axis=1)
        flat, near = self._near_cells(starts, RADIUS + gap)
        near_mover = (world.flags(MOVER, flat) & near).any(axis=1)
        blocked[0] = waiting & (near_body | near_mover)
        return blocked

    # ------------------------------------------------------------------ sensing
    def _observe(self) -> npt.NDArray[np.float32]:
        """Observations with the obstacle, robot and pheromone channels from the sensors."""
        world, arena, pc = self.world, self.arena, self.options
        pose = arena.read()
        self._pose = pose
        sensing = np.flatnonzero(arena.in_space)
        if not len(sensing):
            return self.observer.observe(world)
        started = time.perf_counter()
        centres = pose[sensing, :2]
        angles = ray_angles(pose[sensing, 2])
        occupied = (self._boxes | world.flags(MOVER)).reshape(world.padded_height, world.padded_width)
        distance, hit_robot = cast_rays(centres, angles, occupied, self.cell, self.ellipses)
        value = ir_readings(distance, self.noise_rng if pc.ir_noise else None)
        obstacle, robot = sense_cells(angles, value, hit_robot, self.obstacle_mm, self.robot_mm)
        robot[:, 4] = True
        levels, true_levels = ground_levels(
            centres, world.pheromone()[0], world.levels, self.cell, self.noise_rng if pc.ground_noise else None
        )
        obs = self.observer.observe(world, SensedCells(sensing, obstacle, robot, levels))
        sensed_at = time.perf_counter()
        self.seconds["sensors"] += sensed_at - started
        if pc.sensor_truth:
            sensed = np.where(obstacle, 1, np.where(robot, 2, 0))
            true = self._true_cells(sensing, centres)
            counted = world.status[0, sensing] == ACTIVE
            self.true_cells[sensing] = true
            ir_wrong = (sensed[:, NEIGHBOURS] != true[:, NEIGHBOURS])[counted]
            ground_wrong = (levels[:, NEIGHBOURS] != true_levels[:, NEIGHBOURS])[counted]
            self.sensor_errors += (int(ir_wrong.sum()), int(ground_wrong.sum()))
            self.sensor_checked += (ir_wrong.size, ground_wrong.size)
            self.seconds["truth"] += time.perf_counter() - sensed_at
        return obs

    def _true_cells(self, robots: IntArr, centres: FloatArr) -> IntArr:
        """``(K, 9)`` true Moore states in the sensors' sense: 1 when the body moved toward the
        cell would touch an obstacle within the obstacle threshold distance, 2 when it would
        touch a robot within the robot threshold distance, else 0 (own cell: 2)."""
        space = self.arena.space
        obstacle_mm, robot_mm = self.obstacle_mm, self.robot_mm
        length = max(obstacle_mm, robot_mm)
        out = np.zeros((len(robots), 9), dtype=np.int64)
        out[:, 4] = 2
        steps = MOORE[:, ::-1].astype(np.float64)  # (9, 2) x, y: a diagonal move is sqrt(2) longer
        for k, i in enumerate(robots.tolist()):
            query = pymunk.ShapeFilter(group=i + 1)
            start = centres[k]
            for m in NEIGHBOURS.tolist():
                end = start + steps[m] * length
                hit = space.segment_query_first(tuple(start), tuple(end), RADIUS - 1.0, query)
                if hit is None:
                    continue
                gap = hit.alpha * length  # along each axis the move's component
                if hit.shape is not None and hit.shape.filter.categories & CAT_ROBOT:
                    out[k, m] = 2 if gap <= robot_mm else 0
                else:
                    out[k, m] = 1 if gap <= obstacle_mm else 0
        return out

    # ------------------------------------------------------------------ metrics
    def episode_metrics(self, b: int) -> dict[str, Any]:
        """The grid's metrics over the bodies' paths (in cells), with ``collisions`` the
        contacts, and ``PHYSICS_METRICS``."""
        metrics = self.scoring.episode_metrics(b)
        errors, checked = self.sensor_errors, np.maximum(self.sensor_checked, 1)
        metrics.update(
            collisions=int(self.obstacle_contacts.sum()) + self.robot_contacts,
            obstacle_contacts=int(self.obstacle_contacts.sum()),
            robot_contacts=int(self.robot_contacts),
            sim_seconds=float(self.sim_seconds),
            path_length_mm=float(self.scoring.path_length[b].sum() * self.cell),
            sensor_error_rate=float(errors.sum() / checked.sum()),
            ir_error_rate=float(errors[0] / checked[0]),
            ground_error_rate=float(errors[1] / checked[1]),
            cell_mm=float(self.cell),
        )
        return metrics

    def extra_infos(self, robots: npt.NDArray[np.int64]) -> dict[str, list[Any]]:
        """``pose`` and ``true_cells`` of ``robots`` (see ``info_keys``): fresh arrays of
        shape (3,) float64 ((-1, -1, 0) while waiting, like the cell) and (9,) int64."""
        poses = self._pose[robots, :3].copy()
        poses[self.world.status[0, robots] == WAITING] = (-1.0, -1.0, 0.0)
        return {"pose": list(poses), "true_cells": list(self.true_cells[robots].copy())}

    def render_rgb(self, b: int = 0, rays: bool | None = None) -> npt.NDArray[np.uint8]:
        """An RGB frame: cells, trail and bodies; with the IR rays when ``rays`` (default: the
        config's ``render_rays``)."""
        pose = self._pose
        segments = None
        if rays if rays is not None else self.options.render_rays:
            inside = np.flatnonzero(self.arena.in_space)
            angles = ray_angles(pose[inside, 2])  # (K, 36)
            units = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
            starts = pose[inside, None, :2] + RADIUS * units
            segments = (starts.reshape(-1, 2), (starts + IR_RANGE * units).reshape(-1, 2))
        cell_px = max(4, min(16, round(640 / max(self.world.height, self.world.width))))
        return render_bodies(self.world, pose[:, :3], self.cell, RADIUS, cell_px, segments)

    def poses(self) -> FloatArr:
        """``(N, 3)`` x, y (mm) and angle of every robot body (NaN while waiting), as read at
        the end of the last step or reset."""
        return self._pose[:, :3].copy()
