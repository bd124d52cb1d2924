"""Only what pyproject.toml cannot say: the top-level ``conf/`` folder ships as ``giga.conf``."""

from setuptools import find_packages, setup

setup(packages=find_packages(include=["giga", "giga.*"]) + ["giga.conf"])
