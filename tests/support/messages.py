"""Messages for tests, with every field given."""

from kerberos.world.messages import ActorHealth, DriveCommand

NO_CAUSE = dict(cause_camera="none", cause_seq=0, cause_t_ns=0)


def health(actor: str = "probe", state: str = "running", **kw) -> ActorHealth:
    fields = dict(t_ns=0, robot="test", actor=actor, state=state, device="", handled=0, dropped_bad=0, dropped_overflow=0,
                  refused=0, frames_torn=0, errors=0, device_losses=0, restarts=0, last_error="",
                  latency_n=0, latency_p50_ms=0.0, latency_p99_ms=0.0)
    return ActorHealth(**{**fields, **kw})


def drive(t_ns: int = 0, y_m: float = 0.0, mode: str = "stop", **kw) -> DriveCommand:
    return DriveCommand(t_ns=t_ns, target_x_m=0.0, target_y_m=y_m, target_theta_rad=0.0, mode=mode,
                        max_speed_mps=kw.pop("max_speed_mps", 1.0), **{**NO_CAUSE, **kw})
