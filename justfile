# rotorvib recipes; CI (.ci/run) runs fmt-check, lint and test exactly as below.

# Run the default scenario of the README (the generic 5-blade helicopter).
run:
    cargo run --release -- run scenarios/generic-5-blade.toml

# The small five-mass example of the user guide.
run-example:
    cargo run --release -- run scenarios/example-plant.toml

# The frequency response of the example plant's matrices.
frf:
    cargo run --release -- frf --a scenarios/data/example-plant/A.mtx --b scenarios/data/example-plant/B.mtx --c scenarios/data/example-plant/C.mtx --d scenarios/data/example-plant/D.mtx --input-names scenarios/data/example-plant/inputs.txt --output-names scenarios/data/example-plant/outputs.txt --freq-hz 1,100,400 --log --out results/frf/example-plant.csv

fmt:
    cargo fmt --all

fmt-check:
    cargo fmt --all --check

lint:
    cargo clippy --workspace --all-targets --release -- -D warnings

test:
    cargo test --workspace --release

doc:
    RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps

# Criterion benchmarks (several minutes); pass a filter, e.g. `just bench n=400`.
bench *FILTER:
    cargo bench --bench frequency_response -- {{FILTER}}

# rotorvib against python-control and numpy on the same plants (needs: pip install control slycot threadpoolctl).
bench-peers:
    cargo build --release
    python3 benches/peer_frf.py --out docs/performance-peer.md

ci: fmt-check lint test
