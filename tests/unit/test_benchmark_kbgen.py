"""benchmarks/kbgen.py: the generated knowledge bases the handler benchmarks measure."""

from __future__ import annotations

from pathlib import Path

import pytest

from sfxeh import check_knowledge, load_knowledge
from scripts import script

REPO = Path(__file__).resolve().parents[2]


def _kbgen() -> object:
    return script("benchmarks/kbgen.py", "sfxeh_test_kbgen")


@pytest.mark.parametrize("n", [10, 30])  # two of the benchmarks' sizes (10 to 300)
def test_regression_the_benchmarks_generated_knowledge_bases_load(tmp_path: Path, n: int) -> None:
    """`sfxeh check` came to refuse sensors with `data: none` whose data a challenge reads, and
    the generated knowledge bases had them: bench_handler and bench_calls could measure nothing
    but the paper's plan, and nothing said so."""
    root = _kbgen().generate(n, tmp_path)  # type: ignore[attr-defined]
    kb = load_knowledge(root)
    assert len(kb.strategy.plan(kb.strategy.initial).sensors) >= n
    _, problems = check_knowledge(root)
    assert not [p for p in problems if p.severity == "error"]
