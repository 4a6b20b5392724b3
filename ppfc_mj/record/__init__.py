"""The Rerun recording of a run (:mod:`.writer`), its layout and blueprint (:mod:`.layout`) and
the Arrow columns it is built from (:mod:`.columns`)."""

from ppfc_mj.record.writer import RecordingError, write_recording

__all__ = ["write_recording", "RecordingError"]
