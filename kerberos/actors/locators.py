"""Ball locator actors: the stereo pipeline (seed 4.3.5) and the fisheye pipeline (4.4.2).

They map frames from the grabbers' rings without copying, run the pure locators of
``kerberos.world.vision`` and publish robot-local ball observations that name the newest
frame they came from (for the latency of what they cause). A frame whose slot was
overwritten while it was being processed (a torn read) is dropped, never used; a frame
reference that does not fit its ring (a slot it does not have, another size) is refused.
"""

from __future__ import annotations

import dataclasses
import math

from kerberos.actors.base import Actor, Out
from kerberos.actors.rings import RingReader
from kerberos.io.datasets import (
    load_ball_classifier, load_color_table, load_fisheye_calibration, load_stereo_calibration,
)
from kerberos.world.pairing import StereoPairer
from kerberos.world.pan import PanTracker, SlipWatch
from kerberos.world.pan_check import PanOffsetCheck
from kerberos.world.vision.colors import ColorTable
from kerberos.world.vision.locate import FisheyeBallLocator, StereoBallLocator, not_seen


class StereoLocator(Actor):
    name = "stereo_locator"
    consumes = (("frame", {"camera": "left"}), ("frame", {"camera": "right"}), ("pan_state", {}),
                ("ball_fisheye", {}))
    produces = ("ball_stereo",)

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        self.reader: RingReader | None = None

    async def start(self, ctx) -> None:
        c = self.cfg
        v = c.vision
        self.core = StereoBallLocator(
            c.robot, c.field, load_color_table(v.color_table) if v.color_table else ColorTable.from_hsv(),
            min_area_px=v.stereo_min_area_px, min_roundness=v.stereo_min_roundness,
            frame_period_ns=v.frame_period_ns,
            calibration=load_stereo_calibration(v.stereo_calibration) if v.stereo_calibration else None,
            classifier=load_ball_classifier(v.ball_classifier) if v.ball_classifier else None)
        self.pairer = StereoPairer.for_frame_period(v.frame_period_ns)
        self.pan = PanTracker(c.robot.pan_home_rad, c.robot.pan_max_speed_radps, c.robot.pan_accel_radps2)
        self.lost = PanOffsetCheck(tuple(c.robot.T_robot_head(0.0)[:2, 3]))  # steps the stepper lost
        self.slips = SlipWatch(c.robot.pan_max_speed_radps, c.robot.pan_accel_radps2)  # ... perhaps just now
        self.reader = RingReader(ctx.bus.robot)

    async def on_message(self, topic, msg, now_ns):
        if topic == "pan_state":
            if msg.homing:
                self.lost.reset()  # the board counts from its switch again
            self.pan.update(msg)
            self.slips.report(msg)
            return []
        if topic == "ball_fisheye":
            self.lost.fisheye(msg)
            return []
        pair = self.pairer.add(msg)
        if pair is None:
            return []
        left, right = pair
        newest = max(left, right, key=lambda r: r.t_ns)
        if self.pan.homing_at(left.t_ns) or self.pan.homing_at(right.t_ns):
            self.stats.extra["homing"] = self.stats.extra.get("homing", 0) + 1  # pan unknown: no fix
            return [Out("ball_stereo", _caused_by(not_seen("stereo", left.t_ns, left.seq, miss="homing"), newest))]
        vl, vr = self.reader.view(left), self.reader.view(right)
        if vl is None or vr is None:
            self.stats.frames_torn += 1
            return []
        rate = max(abs(self.pan.rate_at(left.t_ns)), abs(self.pan.rate_at(right.t_ns)))
        off = self.lost.offset_rad
        obs = self.core.locate(vl.pixels, left.t_ns, vr.pixels, right.t_ns, self.pan.angle_at(left.t_ns) - off,
                               self.pan.angle_at(right.t_ns) - off, left.seq, rate)
        if not (vl.valid() and vr.valid()):
            self.stats.frames_torn += 1  # overwritten while we read it: drop the result
            return []
        self.lost.stereo(obs, off)
        self.stats.extra["pan_offset_deg"] = round(math.degrees(self.lost.offset_rad), 2)
        stop = self.slips.stop_ns
        if obs.seen and self.slips.suspect(left.t_ns, self.lost.offset_rad,
                                           None if stop is None else self.lost.measured_since(stop)):
            # the head may have run on past its count: the fix teaches the pan check, the RPS waits
            self.stats.extra["pan_slip"] = self.stats.extra.get("pan_slip", 0) + 1
            miss = not_seen("stereo", left.t_ns, left.seq, obs.bearing_rad, obs.blob_area_px, miss="pan_slip")
            return [Out("ball_stereo", _caused_by(dataclasses.replace(miss, pan_offset_rad=self.lost.offset_rad), newest))]
        # the offset goes on with the fix, so that the head is aimed by it (the planner's pan command)
        return [Out("ball_stereo", _caused_by(dataclasses.replace(obs, pan_offset_rad=self.lost.offset_rad), newest))]

    def close(self) -> None:
        if self.reader is not None:
            self.reader.close()


class FisheyeLocator(Actor):
    name = "fisheye_locator"
    consumes = (("frame", {"camera": "fisheye"}),)
    produces = ("ball_fisheye",)

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        self.reader: RingReader | None = None

    async def start(self, ctx) -> None:
        c = self.cfg
        table = load_color_table(c.vision.color_table) if c.vision.color_table else ColorTable.from_hsv()
        cal = c.vision.fisheye_calibration
        self.core = FisheyeBallLocator(c.robot, c.field, table,
                                       min_area_px=c.vision.fisheye_min_area_px,
                                       min_roundness=c.vision.fisheye_min_roundness,
                                       robots=c.vision.fisheye_robots,
                                       lines=c.rps.localization.enabled,  # for the RPS's self-localisation
                                       calibration=load_fisheye_calibration(cal) if cal else None)
        self.reader = RingReader(ctx.bus.robot)

    async def on_message(self, topic, msg, now_ns):
        v = self.reader.view(msg)
        if v is None:
            self.stats.frames_torn += 1
            return []
        obs = self.core.locate(v.pixels, msg.t_ns, msg.seq)
        if not v.valid():
            self.stats.frames_torn += 1
            return []
        return [Out("ball_fisheye", _caused_by(obs, msg))]

    def close(self) -> None:
        if self.reader is not None:
            self.reader.close()


def _caused_by(obs, ref):
    """The observation naming the frame it came from."""
    return dataclasses.replace(obs, cause_camera=ref.camera, cause_seq=ref.seq, cause_t_ns=ref.t_ns)
