"""Recording every tick to MCAP, and reading recordings back.

``records`` (the tick record dataclass and its pure protobuf converters) and ``scene`` (the
Foxglove picture) import no MCAP; ``writer`` (the :class:`~.writer.Recorder` and its thread) and
``reader`` are the edges. Nothing is re-exported here, so importing ``records`` stays light.
See docs/recording.md.
"""
