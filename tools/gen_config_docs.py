"""Regenerate the reference tables of docs/config.md from the registry and the schema.

    python tools/gen_config_docs.py            # rewrites docs/config.md between its markers

tests/test_registry.py fails when the file is out of date.
"""

from pathlib import Path

from tvsmc.config_schema import write_docs

if __name__ == "__main__":
    path = Path(__file__).resolve().parents[1] / "docs" / "config.md"
    print(("wrote " if write_docs(path) else "unchanged ") + str(path))
