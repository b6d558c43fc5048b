"""Checking and simulating a design: `syncgen verify` and `syncgen simulate`.

Owns: the report of checks (`verify`), the linear stability certificate (`certify`), the
rounding-error bound of the C step (`roundoff`), the compiled validation simulation (`simulate`)
and its metrics (`metrics`), the compliant drives' resonances and sampled plant (`twomass`), what the
disturbance compensation rejects on an arm's dynamics (`dynamicscheck`), Monte Carlo sweeps (`sweep`),
plots (`plots`, matplotlib, imported
only when plots are asked for) and the HTML report of a spec (`report`; `report_header` reads the
generated header's API back).
The library API (`syncgen.api`) calls `verify.verify` and `simulate.simulate`.
May import: every stage below it (`syncgen.synthesis`, `syncgen.emit`, `syncgen.spec`,
`syncgen.toolchain`), `syncgen.errors`.
"""

