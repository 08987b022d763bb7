# Every target builds its own virtualenv with python3.12 (see .python-version) on first use.
PYTHON ?= python3.12
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export HF_HUB_OFFLINE ?= 1
# A hint, never a failure: without FFmpeg's libraries LeRobot decodes video with PyAV (see README.md, "FFmpeg").
FFMPEG_HINT = @command -v ffmpeg >/dev/null 2>&1 || echo "note: ffmpeg is not on PATH; LeRobot's torchcodec video decoding needs it (Debian/Ubuntu: sudo apt-get install ffmpeg), see README.md 'FFmpeg'"

# Test files run in parallel processes, a whole file per process (--dist loadfile: a file's shared
# fixtures, such as the benchmark tests' smoke run, are made once). 2 fits the 2-core machines the
# suite is timed on; `make test TEST_WORKERS=0` runs it in one process.
TEST_WORKERS ?= 2

.PHONY: install demo lint format test test-all bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/pip install -e '.[test]'
	touch $(STAMP)

install: $(STAMP)
	$(FFMPEG_HINT)

demo: $(STAMP)
	$(FFMPEG_HINT)
	$(BIN)/plato-demo

# LeRobot's ruff rules and formatter (pyproject.toml); `make format` applies them, `make lint` checks them.
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

test: $(STAMP)
	$(FFMPEG_HINT)
	$(BIN)/python -m pytest -m "not slow" -n $(TEST_WORKERS) --dist loadfile tests

test-all: $(STAMP)
	$(FFMPEG_HINT)
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile tests

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_block2d.py

clean:
	rm -rf $(VENV) outputs
