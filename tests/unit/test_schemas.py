# SPDX-License-Identifier: MIT
"""Each schema of docs/schemas/ loads on its own: a consumer that validates a
topic's messages with that topic's one file must resolve every $ref in it.
The schemas refer to each other by urn: ids; each file therefore embeds, in
its $defs under the other schema's name and $id (JSON Schema 2020-12
bundling), a copy of every schema it refers to, directly or not. This test
checks that the copies are there and are exactly the other files (so they
cannot drift), that every file is a valid 2020-12 schema, and that every
$ref resolves from the file alone. --write brings the copies up to date.

usage: test_schemas.py [--write]"""

import json
import os
import re
import sys

try:
    import jsonschema
except ImportError:
    sys.exit("test_schemas: the python3-jsonschema module is missing: "
             "apt-get install python3-jsonschema")

DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs", "schemas")
URN = "urn:smamid:schema:v1:"


def load_all():
    out = {}
    for f in sorted(os.listdir(DIR)):
        if f.endswith(".schema.json"):
            with open(os.path.join(DIR, f)) as fh:
                out[f[:-len(".schema.json")]] = json.load(fh)
    return out


def own(schema, names):
    """The schema without the copies it embeds: what others embed of it."""
    s = dict(schema)
    s.pop("$schema", None)
    if "$defs" in s:
        s["$defs"] = {k: v for k, v in s["$defs"].items() if k not in names}
        if not s["$defs"]:
            del s["$defs"]
    return s


def refs(node):
    if isinstance(node, dict):
        for k, v in node.items():
            if k == "$ref" and isinstance(v, str):
                yield v
            else:
                yield from refs(v)
    elif isinstance(node, list):
        for v in node:
            yield from refs(v)


def needs(name, owns):
    """Every other schema name refers to, directly or through another."""
    seen, todo = set(), [name]
    while todo:
        for r in refs(owns[todo.pop()]):
            m = re.match(re.escape(URN) + r"([a-z-]+)", r)
            if m and m.group(1) != name and m.group(1) not in seen:
                seen.add(m.group(1))
                todo.append(m.group(1))
    return sorted(seen)


def bundled(name, schemas, owns):
    s = dict(schemas[name])
    defs = {k: v for k, v in s.get("$defs", {}).items() if k not in schemas}
    for other in needs(name, owns):
        defs[other] = owns[other]
    if defs:
        s["$defs"] = defs
    return s


def main():
    schemas = load_all()
    owns = {n: own(s, schemas) for n, s in schemas.items()}
    bad = 0
    for name, s in schemas.items():
        want = bundled(name, schemas, owns)
        if "--write" in sys.argv:
            if want != s:
                with open(os.path.join(DIR, f"{name}.schema.json"), "w") as f:
                    json.dump(want, f, indent=2, ensure_ascii=False)
                    f.write("\n")
                print(f"{name}: copies brought up to date")
            continue
        if want != s:
            print(f"{name}.schema.json: its embedded copies of {needs(name, owns)} differ from "
                  f"the files (tests/unit/test_schemas.py --write)")
            bad = 1
            continue
        jsonschema.Draft202012Validator.check_schema(s)
        resolver = jsonschema.RefResolver.from_schema(s)  # the one file, no store
        for r in refs(s):
            try:
                resolver.resolve(r)
            except jsonschema.RefResolutionError as e:
                print(f"{name}.schema.json: {r} does not resolve from the file alone: {e}")
                bad = 1
        print(f"{name}: loads alone ({len(list(refs(s)))} refs; embeds {needs(name, owns) or 'none'})")
    return bad


if __name__ == "__main__":
    sys.exit(main())
