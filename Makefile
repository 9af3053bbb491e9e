# Quick start: `make demo` (set up .venv, convert the bundled sample) and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo lint test bench clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e ".[test]"
	@touch $(STAMP)

demo: $(STAMP)
	@mkdir -p out
	$(BIN)/heightnorm normal examples/gravel.png -o out/gravel_normal.png --overwrite \
	    --preview out/gravel_preview.png --preview-albedo input

lint: $(STAMP)
	$(BIN)/ruff check heightnorm tests benchmarks docs

test: lint
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e ".[test,bench]"
	$(BIN)/python benchmarks/bench_normals.py
	$(BIN)/python benchmarks/bench_cli.py
	$(BIN)/python benchmarks/bench_preview.py
	$(BIN)/python benchmarks/bench_detail.py
	$(BIN)/python benchmarks/bench_studio.py
	$(BIN)/python benchmarks/bench_maps.py --size 2048

clean:
	rm -rf $(VENV) out build *.egg-info .pytest_cache
