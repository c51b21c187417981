"""The docs name tests that exist (docs/reliability.md is a catalogue of tests)."""

import re

import pytest

from helpers import ROOT

REF = re.compile(r"`(tests/[\w/]+\.py)(?:::(\w+))?(?:\[[^\]`]*\])?")
DOCS = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]


def _references():
    for doc in DOCS:
        for m in REF.finditer(doc.read_text()):
            yield doc.name, m.group(1), m.group(2) or ""
        # continuation references in a table cell: `::test_other`
        for line in doc.read_text().splitlines():
            files = REF.findall(line)
            for name in re.findall(r"`::(\w+)", line):
                if files:
                    yield doc.name, files[-1][0], name


REFERENCES = sorted(set(_references()))


def test_reliability_catalogue_names_tests():
    assert sum(1 for doc, _, _ in REFERENCES if doc == "reliability.md") >= 40


@pytest.mark.parametrize("doc,path,name", REFERENCES)
def test_every_test_named_in_the_docs_exists(doc, path, name):
    file = ROOT / path
    assert file.is_file(), f"{doc} names {path}, which does not exist"
    if name:
        assert re.search(rf"^def {name}\(", file.read_text(), re.M), f"{doc}: {path}::{name}"
