"""giga's contract tests on every option this package registers, built from its shipped configs."""

from giga.testing.registered import contract_tests

globals().update(contract_tests("giga-orbslam3"))
