# The README's two commands: `make demo` (the main job, `taxel demo`: seed 000's loop in the MuJoCo
# simulator and seed 003's affordances, written to runs/demo/REPORT.md) and `make test`. Both run the
# idempotent set-up first. `make tour` walks through the commands on the bundled recordings;
# `make compare` runs taxel's offline learners beside d3rlpy's, `make side-by-side` times training
# runs that share the cores, and `make fuzz` the readers' fuzz targets for a few minutes each (none
# is part of `make test`, which replays the fuzz corpora).
.PHONY: setup demo tour test bench compare side-by-side fuzz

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

side-by-side:
	bench/side_by_side.sh

fuzz:
	scripts/fuzz.sh
