"""Maps the repository's plugins/ directory to the importable package ``lexibench_plugins``.

Everything else is in pyproject.toml; setuptools' declarative find cannot rename a
directory with all its subpackages, so the list is computed here.
"""

from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["lexibench", "lexibench.*"])
    + ["lexibench_plugins"]
    + [f"lexibench_plugins.{p}" for p in find_packages("plugins")],
    package_dir={"lexibench_plugins": "plugins"},
)
