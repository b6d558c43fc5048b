"""The result of `syncgen verify`: one `Check` per figure (name, value, threshold, verdict, the spec key it
concerns) and the `Report` that lists them."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ..errors import escape


@dataclass(frozen=True)
class Check:
    name: str
    value: float | str | None
    threshold: str
    passed: bool
    path: str = ""           # the spec key it concerns
    detail: str = ""


@dataclass(frozen=True)
class Report:
    spec: str
    checks: tuple[Check, ...]
    elapsed: float

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def as_dict(self) -> dict:
        return {"spec": self.spec, "passed": self.passed, "elapsed_s": round(self.elapsed, 3),
                "checks": [asdict(c) for c in self.checks]}

    def text(self) -> str:
        rows = []
        for c in self.checks:
            value = c.value if isinstance(c.value, str) or c.value is None else f"{c.value:.4g}"
            rows.append(f"{'PASS' if c.passed else 'FAIL'}  {c.name:<44} {value!s:>13}  {c.threshold:<20}"
                        f"{'  [' + c.path + ']' if c.path else ''}{'  ' + c.detail if c.detail else ''}")
        verdict = "all checks passed" if self.passed else \
            f"{sum(not c.passed for c in self.checks)} of {len(self.checks)} checks FAILED"
        return "\n".join([f"syncgen verify {escape(self.spec, 200)}"] + rows + [f"{verdict} ({self.elapsed:.1f} s)"])
