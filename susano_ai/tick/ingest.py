"""The tick's ingest: raw vision and referee datagrams in, the tracker and the referee state
updated. Pure: the datagrams come with their receive times; the daemon, replay and the ``world``
command all feed it the same way."""

from __future__ import annotations

from collections.abc import Sequence

from ..config import Config
from ..datagram import Datagram  # (receive time ns, bytes, sender)
from ..referee import RefereeDecoder, RefereeLimits, RefereeState
from ..tracker import Tracker, side_from_referee
from ..units import ms_to_ns
from ..vision.codec import DecoderLimits, VisionDecoder
from ..vision.frames import CameraFrame, GeometryFrame


class Ingest:
    """Decodes datagrams and keeps the tracker, the latest referee state and the time of the
    latest camera frame (the vision feed's age is measured from it)."""

    def __init__(self, cfg: Config) -> None:
        self._team = cfg.team
        self._pin_field = cfg.field.pin
        v, r = cfg.vision, cfg.referee
        limits = DecoderLimits(
            outside_margin_mm=v.outside_margin_mm,
            time_reset_frames=v.time_reset_frames,
            clock_tolerance_ns=ms_to_ns(v.clock_tolerance_ms),
            max_delay_ns=ms_to_ns(v.max_delay_ms),
            delay_jitter_ns=ms_to_ns(v.delay_jitter_ms),
            geometry_tolerance=v.geometry_tolerance,
        )
        self.decoder = VisionDecoder(cfg.geometry, limits)
        self.referee_decoder = RefereeDecoder(
            RefereeLimits(
                time_reset_packets=r.time_reset_packets,
                clock_tolerance_ns=ms_to_ns(r.clock_tolerance_ms),
                max_delay_ns=ms_to_ns(r.max_delay_ms),
                max_counter_jump=r.max_counter_jump,
            )
        )
        self.tracker = Tracker(cfg.team, cfg.tracker, cfg.geometry)
        self.referee: RefereeState | None = None
        self.last_vision_ns: int | None = None

    def feed(self, vision: Sequence[Datagram], referee: Sequence[Datagram] = ()) -> None:
        """Referee first (it may change the playing side), then vision, oldest first."""
        for t_recv, data, _sender in referee:
            self.feed_referee(t_recv, data)
        for t_recv, data, _sender in vision:
            self.feed_vision(t_recv, data)

    def feed_referee(self, t_recv: int, data: bytes) -> None:
        state = self.referee_decoder.decode(data, t_recv)
        if state is None:
            return
        self.referee = state
        side = state.blue_team_on_positive_half
        if self._team.side_from_referee and side is not None:
            self.tracker.set_side(side_from_referee(self._team.color, side))

    def feed_vision(self, t_recv: int, data: bytes) -> None:
        for item in self.decoder.decode(data, t_recv):
            if isinstance(item, CameraFrame):
                self.tracker.update(item)
                self.last_vision_ns = t_recv
            elif isinstance(item, GeometryFrame) and not self._pin_field:
                self.tracker.update_geometry(item)

    def rejections(self) -> dict[str, int]:
        """Rejected datagrams and detections by reason, and the senders followed onto a new
        clock or state (``vision.camera_restarts``, ``referee.resyncs``), as tick-record
        counters."""
        counts = {f"vision_rejected.{k}": n for k, n in self.decoder.rejections.items()}
        counts.update(
            {f"referee_rejected.{k}": n for k, n in self.referee_decoder.rejections.items()}
        )
        if restarts := self.decoder.accepted["camera_restart"]:
            counts["vision.camera_restarts"] = restarts
        if resyncs := self.referee_decoder.resyncs:
            counts["referee.resyncs"] = resyncs
        return counts
