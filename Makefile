# Convenience targets; each only calls the scripts the README documents.
.PHONY: venv demo test bench clean
venv:
	bash scripts/setup_venv.sh
demo:
	bash scripts/demo.sh
test:
	bash scripts/test.sh
bench: venv
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python -m cormcts_ros.bench_ros
clean:
	rm -rf .venv build install log .pytest_cache
