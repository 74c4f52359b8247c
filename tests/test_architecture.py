"""The design as written in docs/architecture.md holds in the code.

* the layer diagram lists the layers of the import-linter contract, in order;
* every module of the package belongs to a layer of the contract;
* the worked examples (how to add a field model, an estimator, …) run;
* nothing in src/ or docs/ points outside the repository.
"""

from __future__ import annotations

import configparser
import pkgutil
import re
from pathlib import Path

import pytest

import electrolocation

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"


def _contract_layers() -> list[str]:
    config = configparser.ConfigParser()
    config.read(ROOT / ".importlinter", encoding="utf-8")
    text = config["importlinter:contract:layers"]["layers"]
    return [" | ".join(part.strip().removeprefix("electrolocation.")
                       for part in line.split("|"))
            for line in text.strip().splitlines()]


def _doc_layers() -> list[str]:
    text = DOC.read_text(encoding="utf-8")
    block = text.split("<!-- layers:", 1)[1].split("```text", 1)[1].split("```", 1)[0]
    rows = []
    for line in block.strip().splitlines():
        names = re.split(r"\s{2,}", line.strip(), maxsplit=1)[0]
        rows.append(" | ".join(part.strip() for part in names.split("|")))
    return rows


def test_the_documented_layers_are_the_contract():
    assert _doc_layers() == _contract_layers()


def test_every_module_belongs_to_a_layer():
    layered = {name for row in _contract_layers() for name in row.split(" | ")}
    top = {info.name for info in pkgutil.iter_modules(electrolocation.__path__)}
    assert top - layered == set(), "add these modules to .importlinter and the diagram"
    assert layered - top == set(), "the contract names modules that do not exist"


def _examples() -> list[str]:
    text = DOC.read_text(encoding="utf-8")
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_the_worked_examples_run():
    blocks = _examples()
    assert len(blocks) >= 6
    namespace: dict = {"__name__": "architecture_examples"}
    for block in blocks:           # in order: later examples use earlier ones' names
        exec(compile(block, str(DOC), "exec"), namespace)


@pytest.mark.parametrize("folder", ["src", "docs"])
def test_nothing_points_outside_the_repository(folder):
    pattern = re.compile(r"\.\./shared|PHYSICS\.md|ARCHITECTURE\.md|/work/")
    found = [f"{path.relative_to(ROOT)}:{number}"
             for path in (ROOT / folder).rglob("*") if path.suffix in (".py", ".md", ".toml")
             for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
             if pattern.search(line)]
    assert found == []
