# The README's two commands: `make demo` (the main job on bundled data) and `make test`.
# Both run the idempotent set-up first.
.PHONY: setup demo test bench

setup:
	@scripts/setup.sh

demo: setup
	cargo build --quiet
	scripts/demo.sh "$${CARGO_TARGET_DIR:-target}/debug/taxel"

test: setup
	cargo test --workspace

bench: setup
	cargo bench --workspace
