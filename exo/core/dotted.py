"""Dotted keys ('plant.hydraulics.supply_pressure') into nested dicts and settings schemas.

The one place the project walks a dotted key: scenario overrides, saved scenarios, sweeps,
tuning and identification all go through these functions.
"""


class DottedKeyError(LookupError):
    """A dotted key that does not lead where asked; the message names the key."""


def lookup(tree, key):
    """The value at ``key`` in the nested dict ``tree``; raises DottedKeyError naming the key."""
    node = tree
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise DottedKeyError(f"no such key '{key}'")
        node = node[part]
    return node


def assign(tree, key, value):
    """Set ``key`` in ``tree`` to ``value`` in place, creating sections on the way."""
    parts = key.split(".")
    node = tree
    for depth, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise DottedKeyError(f"key '{'.'.join(parts[: depth + 1])}' is not a section")
        node = child
    node[parts[-1]] = value


def remove(tree, key):
    """Remove ``key`` from ``tree`` in place, and the sections it leaves empty; a missing key
    is no error."""
    head, _, rest = key.partition(".")
    if head not in tree:
        return
    if rest:
        if isinstance(tree[head], dict):
            remove(tree[head], rest)
            if not tree[head]:
                del tree[head]
    else:
        del tree[head]


def flatten(tree, prefix=""):
    """{dotted key: value} of every leaf of ``tree``."""
    leaves = {}
    for name, value in tree.items():
        key = f"{prefix}{name}"
        if isinstance(value, dict) and value:
            leaves |= flatten(value, f"{key}.")
        else:
            leaves[key] = value
    return leaves


def schema_field(model, key):
    """The pydantic FieldInfo of ``key`` in the settings class ``model``, or None."""
    info = None
    for part in key.split("."):
        fields = getattr(model, "model_fields", {})
        if part not in fields:
            return None
        info = fields[part]
        model = info.annotation
    return info
