# Shortcuts for the scripts in scripts/ (which work without make, too).
.PHONY: run test perf
run:
	bash scripts/run.sh
test:
	bash scripts/test.sh
perf:
	bash scripts/perf.sh
