"""envtool._streams: the flush before os._exit says whether it worked."""

import io
import sys

from envtool._streams import flush_standard_streams


class _ClosedPipe(io.StringIO):
    def flush(self):
        raise BrokenPipeError(32, "Broken pipe")


def test_both_streams_are_flushed(monkeypatch):
    out, err = io.BytesIO(), io.BytesIO()
    monkeypatch.setattr(sys, "stdout", io.TextIOWrapper(out, write_through=False))
    monkeypatch.setattr(sys, "stderr", io.TextIOWrapper(err, write_through=False))
    print("report", file=sys.stdout)
    print("warning", file=sys.stderr)
    assert out.getvalue() == err.getvalue() == b""  # still in the wrappers' buffers
    assert flush_standard_streams()
    assert out.getvalue() == b"report\n" and err.getvalue() == b"warning\n"


def test_a_closed_pipe_is_reported_and_the_other_stream_still_flushed(monkeypatch):
    err = io.BytesIO()
    monkeypatch.setattr(sys, "stdout", _ClosedPipe())
    monkeypatch.setattr(sys, "stderr", io.TextIOWrapper(err, write_through=False))
    print("warning", file=sys.stderr)
    assert not flush_standard_streams()
    assert err.getvalue() == b"warning\n"


def test_a_missing_stream_is_no_failure(monkeypatch):
    monkeypatch.setattr(sys, "stdout", None)
    assert flush_standard_streams()
