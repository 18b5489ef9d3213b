"""The tests run against the installed package, not the source folder."""

import pathlib

import rhex_gym


def test_package_is_the_installed_wheel():
    path = pathlib.Path(rhex_gym.__file__).resolve()
    assert "site-packages" in path.parts, path
    assert (path.parent / "py.typed").exists()
    assert rhex_gym._rhex.__file__.endswith((".so", ".pyd"))
