# The two newcomer commands (see README): `make demo` and `make test`.
export MUJOCO_GL ?= egl
export HF_HUB_OFFLINE ?= 1
# One torch thread per process: the tests run in two pytest workers (one test file each at a time),
# some with subprocesses side by side, on 2 cores.
export OMP_NUM_THREADS ?= 1
VENV_BIN := .venv/bin

.PHONY: setup demo test bench clean

setup:
	@bash tools/bootstrap.sh

demo: setup
	@$(VENV_BIN)/lerobot-lang demo --out outputs/demo

test: setup
	@$(VENV_BIN)/python -m pytest -q -n 2 --dist loadfile tests

bench: setup
	@$(VENV_BIN)/python benchmarks/run_all.py

clean:
	rm -rf outputs data .pytest_cache
