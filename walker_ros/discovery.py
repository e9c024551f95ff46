"""DDS discovery for a process that starts its participant before the processes it waits for.

Fast DDS (rmw_fastrtps, Jazzy) announces a new participant five times, 100 ms apart, and then once every
3 s. A participant that meets a newer one does not announce itself again at once: so a process that
joined the domain first -- a trial's monitor, which then starts the bridge, the graph and the recorder --
is found by them only at its next periodic announcement, up to 3 s later (a trial's recorder heard of
the monitor's ``/walker/trial_info`` about 2.4 s after the graph's topics). :func:`announcing` gives this
process's participant a longer burst of initial announcements instead: ``count`` of them, ``period_s``
apart, while its children come up. It changes nothing else (the transports and the discovery range stay
rmw_fastrtps's: ``ROS_AUTOMATIC_DISCOVERY_RANGE``), and it leaves a profile the user chose alone.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator

__all__ = ["announcing"]

PROFILES_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"

_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="walker_announcing" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>{count}</count>
            <period><sec>0</sec><nanosec>{period_ns}</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
"""


@contextlib.contextmanager
def announcing(count: int = 100, period_s: float = 0.1) -> Iterator[bool]:
    """Within it, a participant this process creates (rmw_fastrtps makes a context's participant with
    the context's first node, not at ``rclpy.init``) announces itself ``count`` times,
    ``period_s`` apart (at most 1 s), before it falls back to the periodic announcement. Yields whether it
    applies: False when ``FASTRTPS_DEFAULT_PROFILES_FILE`` is already set (the user's profile wins).
    The environment is put back on the way out, so the processes started afterwards get none of it."""
    if os.environ.get(PROFILES_ENV):
        yield False
        return
    period_ns = round(min(max(period_s, 0.001), 0.999) * 1e9)
    with tempfile.TemporaryDirectory(prefix="walker_dds_") as tmp:
        path = os.path.join(tmp, "announcing.xml")
        with open(path, "w") as f:
            f.write(_PROFILE.format(count=int(count), period_ns=period_ns))
        os.environ[PROFILES_ENV] = path
        try:
            yield True
        finally:
            os.environ.pop(PROFILES_ENV, None)
