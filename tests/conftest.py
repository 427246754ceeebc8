"""Suite-wide: the fast tests (logic, math, in-process runs on the memory bus) run before the integration
tests that launch real processes, a router and MuJoCo, so a broken rule fails within seconds."""


def pytest_collection_modifyitems(session, config, items):
    items.sort(key=lambda item: item.get_closest_marker("integration") is not None)


from tests.published_arms import robots  # noqa: E402, F401  (the fixture: example-robot-data's robots folder)
