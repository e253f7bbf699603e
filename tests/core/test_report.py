"""The HTML report writer escapes text, formats numbers and links figures relatively."""

from __future__ import annotations

from pathlib import Path

from urushi.core.util.report import Section, format_value, write_html


def test_format_value() -> None:
    assert format_value(0.0028651234) == "0.002865"
    assert format_value(None) == "–"
    assert format_value(True) == "yes"
    assert format_value(12) == "12"


def test_report_escapes_and_links_relatively(tmp_path: Path) -> None:
    fig = tmp_path / "plots" / "a.png"
    fig.parent.mkdir()
    fig.write_bytes(b"\x89PNG")
    s = Section("R <and> m").paragraph("x < y & z").table([{"sample": "C", "R": 0.0554}])
    s.figure(fig, "profile", relative_to=tmp_path)
    out = write_html(tmp_path / "report.html", "Demo", [s])
    text = out.read_text()
    assert "R &lt;and&gt; m" in text and "x &lt; y &amp; z" in text
    assert 'src="plots/a.png"' in text
    assert "<td>0.0554</td>" in text
    assert not list(tmp_path.glob(".report.html*"))  # no temporary file left behind
