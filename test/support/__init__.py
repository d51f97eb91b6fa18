"""Test support shared by the test modules (found through pytest's pythonpath, see pytest.ini)."""
