"""Messages for tests, with every field given."""

from kerberos.world.messages import ActorHealth, DriveCommand, RobotView

NO_CAUSE = dict(cause_camera="none", cause_seq=0, cause_t_ns=0)


def health(actor: str = "probe", state: str = "running", **kw) -> ActorHealth:
    fields = dict(t_ns=0, robot="test", actor=actor, state=state, device="", handled=0, dropped_bad=0, dropped_overflow=0,
                  refused=0, frames_torn=0, errors=0, device_losses=0, restarts=0, last_error="",
                  latency_n=0, latency_p50_ms=0.0, latency_p99_ms=0.0)
    return ActorHealth(**{**fields, **kw})


def drive(t_ns: int = 0, y_m: float = 0.0, mode: str = "stop", **kw) -> DriveCommand:
    return DriveCommand(t_ns=t_ns, target_x_m=0.0, target_y_m=y_m, target_theta_rad=0.0, mode=mode,
                        max_speed_mps=kw.pop("max_speed_mps", 1.0), **{**NO_CAUSE, **kw})


def robot_view(robot="k1", seq=1, t_ns=0, boot=3, acked=0, ball=None, source="stereo", age=0.05, session=9):
    bx, by = ball or (0.0, 0.0)
    return RobotView(t_ns=t_ns, seq=seq, robot=robot, boot=boot, self_x_m=-4.15, self_y_m=0.0, self_theta_rad=1.57,
                     ball_valid=ball is not None, ball_source=source if ball else "none", ball_x_m=bx, ball_y_m=by,
                     ball_z_m=0.11, ball_vx_mps=0.0, ball_vy_mps=0.0, ball_age_s=age, situation="far",
                     target_x_m=-4.15, target_y_m=0.2, intercept_t_s=-1.0, left_mps=0.0, right_mps=0.0, kicks_fired=0,
                     phase="playing", our_score=0, their_score=0, coach_session=session, acked_seq=acked, applied=acked,
                     actors_running=12, actors_total=12)
