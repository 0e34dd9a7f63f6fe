"""Scenario suites: the scenario and suite types and their YAML files (suite.py; the frozen suites in suites/), the
networks a suite names (networks.py), scenario mining from expert logs (mining.py), and the builders that
regenerate the frozen suites (suite_builder.py) and the unseen suite (unseen_suite.py)."""
