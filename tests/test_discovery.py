"""walker_ros.discovery.announcing: a Fast DDS profile for this process's participant only."""

import os
import xml.etree.ElementTree as ET

from walker_ros.discovery import PROFILES_ENV, announcing

NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"


def test_the_profile_is_set_for_the_block_only(monkeypatch):
    monkeypatch.delenv(PROFILES_ENV, raising=False)
    with announcing(count=42, period_s=0.05) as applied:
        assert applied
        path = os.environ[PROFILES_ENV]
        root = ET.parse(path).getroot()
        participant = root.find(f"{NS}participant")
        assert participant.get("is_default_profile") == "true"
        initial = participant.find(f"{NS}rtps/{NS}builtin/{NS}discovery_config/{NS}initialAnnouncements")
        assert initial.find(f"{NS}count").text == "42"
        assert initial.find(f"{NS}period/{NS}nanosec").text == "50000000"
        # nothing else: the transports and the discovery range stay rmw_fastrtps's
        assert [e.tag for e in participant.iter()] == [
            f"{NS}{t}" for t in ("participant", "rtps", "builtin", "discovery_config", "initialAnnouncements",
                                 "count", "period", "sec", "nanosec")]
    assert PROFILES_ENV not in os.environ and not os.path.exists(path)


def test_a_profile_the_user_chose_is_left_alone(monkeypatch, tmp_path):
    mine = tmp_path / "mine.xml"
    monkeypatch.setenv(PROFILES_ENV, str(mine))
    with announcing() as applied:
        assert not applied and os.environ[PROFILES_ENV] == str(mine)
    assert os.environ[PROFILES_ENV] == str(mine)
