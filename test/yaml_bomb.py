"""A "billion laughs" YAML for the tests of the bounded reader (gargaml_learner/safe_yaml.py)."""
from __future__ import annotations


def alias_bomb(key: str, levels: int = 5, width: int = 9) -> str:
    """`levels` anchors of `width` aliases each, the last one the value of `key`: width**levels
    strings when expanded (59049 with the defaults: small enough that a reader without the
    limit survives it in a test, so the test fails there instead of exhausting memory)."""
    lines = [f"l0: &l0 [{', '.join(['lol'] * width)}]"]
    lines += [f"l{k}: &l{k} [{', '.join([f'*l{k - 1}'] * width)}]" for k in range(1, levels)]
    return "\n".join(lines) + f"\n{key}: *l{levels - 1}\n"
