# The README's two commands: `make demo` (the main job, `taxel demo`: seed 000's loop in the MuJoCo
# simulator and seed 003's affordances, written to runs/demo/REPORT.md) and `make test`. Both run the
# idempotent set-up first. `make tour` walks through the commands on the bundled recordings;
# `make compare` runs taxel's offline learners beside d3rlpy's (not part of `make test`).
.PHONY: setup demo tour test bench compare

setup:
	@scripts/setup.sh

demo: setup
	cargo build --quiet
	"$${CARGO_TARGET_DIR:-target}/debug/taxel" demo --out runs/demo

tour: setup
	cargo build --quiet
	scripts/tour.sh "$${CARGO_TARGET_DIR:-target}/debug/taxel"

test: setup
	cargo test --workspace

bench: setup
	cargo bench --workspace

compare:
	bench/compare_d3rlpy.sh
