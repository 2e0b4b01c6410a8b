"""docs/benchmarks.md is written section by section: rerunning one group replaces only its own."""
from pipeline.bench import HEADER, _write_section


def test_a_rerun_group_replaces_its_section_and_keeps_the_others(tmp_path):
    doc = tmp_path / "docs" / "benchmarks.md"
    _write_section(doc, "sim", "### Simulator speed\n\nfirst sim run\n", quick=False, minutes=1.0)
    _write_section(doc, "taps", "taps run\n| a | b |\n", quick=True, minutes=2.0)
    _write_section(doc, "sim", "### Simulator speed\n\nsecond sim run\n", quick=False, minutes=1.5)
    text = doc.read_text()
    assert text.startswith(HEADER)
    assert "second sim run" in text and "first sim run" not in text
    assert "taps run\n| a | b |" in text and "--only taps --quick" in text
    assert text.count("<!-- bench:sim -->") == 1 and text.count("## Simulator speed") == 1
    assert text.index("<!-- bench:sim -->") < text.index("<!-- bench:taps -->")  # order kept
