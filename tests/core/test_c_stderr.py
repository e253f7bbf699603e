"""core/util/c_stderr: what C libraries print on descriptor 2 is caught, and stderr is given back."""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

from urushi.core.util.c_stderr import c_stderr_captured


def _stderr_identity() -> tuple[int, int]:
    st = os.fstat(2)
    return st.st_dev, st.st_ino


def test_lines_printed_on_descriptor_2_are_caught_and_quoted_with_the_file_name(capfd) -> None:
    before = _stderr_identity()
    with c_stderr_captured() as printed:
        os.write(2, b"/data/scans/x.exr: (EXR_ERR_BAD_CHUNK_LEADER) corrupt\n\n  second line  \n")
        assert printed.lines == ["/data/scans/x.exr: (EXR_ERR_BAD_CHUNK_LEADER) corrupt", "second line"]
    assert printed.said(Path("/data/scans/x.exr")) == "x.exr: (EXR_ERR_BAD_CHUNK_LEADER) corrupt; second line"
    assert _stderr_identity() == before and capfd.readouterr().err == ""  # nothing reached the real stderr


def test_captures_in_two_threads_take_turns_and_give_stderr_back() -> None:
    """Two Blender jobs reading images at once: B starts while A's library call runs (it releases the
    GIL) and A ends first; each gets its own lines, and the real stderr is back afterwards (without
    turns, B's end put stderr into A's deleted file)."""
    before = _stderr_identity()
    b_starts, results = threading.Event(), {}

    def read_a() -> None:
        with c_stderr_captured() as printed:
            b_starts.set()
            time.sleep(0.1)  # B reaches its capture meanwhile
            os.write(2, b"a\n")
            results["a"] = printed.lines

    def read_b() -> None:
        b_starts.wait()
        with c_stderr_captured() as printed:
            time.sleep(0.3)  # still reading when A has ended
            os.write(2, b"b\n")
            results["b"] = printed.lines

    threads = [threading.Thread(target=read_a), threading.Thread(target=read_b)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == {"a": ["a"], "b": ["b"]}
    assert _stderr_identity() == before
