# The two commands of the README. Both set everything up first (idempotent).
.PHONY: setup smoke test

setup:
	bash scripts/setup.sh

# The main job on the small default suite: the scripted expert on the smoke tasks.
smoke: setup
	.venv/bin/lexibench run --suite smoke --backbone expert --workers 2 --resume

# The tests. Long end-to-end tests (marked slow) run when CI=true or LEXIBENCH_SLOW=1.
test: setup
	.venv/bin/python -m pytest
