"""A recording of the whole suite decodes, every message of every topic, with the readers
engineers open MCAP files with: Foxglove's own TypeScript stack (@mcap/core,
@foxglove/rosmsg, @foxglove/rosmsg2-serialization, pinned in test/foxglove), Foxglove's
Python decoder (mcap-ros2-support) and rosbags.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_files import counts, decode_with_foxglove, read_with_rosbags
from mcap_ros2.decoder import DecoderFactory
from scenario_files import lump_scenario

from pipe_conveyor_monitor.tools.monitor import main as monitor

pytestmark = pytest.mark.process


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """What the monitor records on a 3 s scenario with a lump."""
    directory = tmp_path_factory.mktemp("suite")
    scenario = lump_scenario(directory / "s.yaml", duration=3.0, lump_start=1.0, lump_duration=1.0)
    assert monitor(["--scenario", str(scenario), "--output", str(directory / "out")]) == 0
    return sorted((directory / "out").glob("*.mcap"))


def test_foxglove_decodes_every_message(recording: list[Path]) -> None:
    decoded = decode_with_foxglove(recording)
    assert decoded == counts(read_with_rosbags(recording))
    assert {"/belt/lateral_force", "/model/lateral_force", "/diagnostics", "/rosout"} <= set(
        decoded
    )


def test_mcap_ros2_support_decodes_every_message(recording: list[Path]) -> None:
    decoded: dict[str, int] = {}
    for path in recording:
        with path.open("rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, _, _ in reader.iter_decoded_messages():
                decoded[channel.topic] = decoded.get(channel.topic, 0) + 1
    assert decoded == counts(read_with_rosbags(recording))
