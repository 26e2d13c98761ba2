#!/usr/bin/env python3
"""Layer check of the core crate: the import graph between its top-level
modules must have no cycle, and no source file may pass MAX_LINES.

A file `src/x.rs` or `src/x/...` belongs to module `x`; `lib.rs` is exempt
(it declares the modules and re-exports). Only `crate::` paths count:
`super::` and `self::` stay inside a module.

Usage: layers.py [SRC_DIR]   (default: rust/core/src next to this script)
"""

import re
import sys
from pathlib import Path

MAX_LINES = 700

# Edges known to close a cycle, each waiting on named work: listed here so the
# check stays on for everything else. An entry that no longer occurs is an
# error, so the list only shrinks.
PENDING = {}

LINE_COMMENT = re.compile(r"//[^\n]*")
BLOCK_COMMENT = re.compile(r"/\*.*?\*/", re.S)
STRING = re.compile(r'"(?:\\.|[^"\\])*"')
USE = re.compile(r"\buse\s+crate::([^;]*);", re.S)
PATH = re.compile(r"\bcrate::([A-Za-z_][A-Za-z0-9_]*)")


def strip(text):
    """Source without comments and string literals (a doc line or a message
    that mentions `crate::x` is no import)."""
    text = BLOCK_COMMENT.sub("", text)
    text = STRING.sub('""', text)
    return LINE_COMMENT.sub("", text)


def use_heads(tree):
    """First segments named by one `use crate::` tree: `a::b` -> {a},
    `{a, b::{c, d}}` -> {a, b}, `*`/`self` name the crate root (none)."""
    tree = tree.strip()
    if tree.startswith("{"):
        heads, depth, item = set(), 0, ""
        for ch in tree[1:-1] + ",":
            if ch == "," and depth == 0:
                m = re.match(r"\s*([A-Za-z_][A-Za-z0-9_]*)", item)
                if m and m.group(1) not in ("self", "super", "crate"):
                    heads.add(m.group(1))
                item = ""
                continue
            depth += ch == "{"
            depth -= ch == "}"
            item += ch
        return heads
    m = re.match(r"([A-Za-z_][A-Za-z0-9_]*)", tree)
    return {m.group(1)} if m and m.group(1) not in ("self", "super") else set()


def module_of(src, path):
    rel = path.relative_to(src)
    if rel.parts == ("lib.rs",):
        return None
    return rel.parts[0][:-3] if len(rel.parts) == 1 else rel.parts[0]


def root_names(src):
    """Names `lib.rs` re-exports at the crate root, mapped to the module they
    come from: `pub use scene::plan::{Overrides, Plan};` -> Overrides, Plan -> scene."""
    lib = src / "lib.rs"
    if not lib.exists():
        return {}
    names = {}
    for m in re.finditer(r"\bpub\s+use\s+(\w+)::([^;]*);", strip(lib.read_text(encoding="utf-8"))):
        rest = m.group(2)
        last = rest[rest.index("{"):] if "{" in rest else rest.split("::")[-1]
        for name in re.findall(r"\w+", last.split(" as ")[-1] if "{" not in last else last):
            names[name] = m.group(1)
    return names


def imports(text, roots):
    """Top-level modules a file names through `crate::`."""
    code = strip(text)
    heads = set()
    for m in USE.finditer(code):
        heads |= use_heads(m.group(1))
    # Paths written inline (`crate::x::f()`) and inside `use` lines alike.
    heads |= {m.group(1) for m in PATH.finditer(USE.sub("", code))}
    return {roots.get(h, h) for h in heads}


def graph(src):
    """(edges {module: {module: [files]}}, long files [(file, lines)], stale pending)."""
    edges, long_files, seen_pending = {}, [], set()
    roots = root_names(src)
    for path in sorted(src.rglob("*.rs")):
        text = path.read_text(encoding="utf-8")
        rel = path.relative_to(src).as_posix()
        lines = text.count("\n") + (not text.endswith("\n") and bool(text))
        if lines > MAX_LINES:
            long_files.append((rel, lines))
        me = module_of(src, path)
        if me is None:
            continue
        edges.setdefault(me, {})
        for other in imports(text, roots):
            if other == me:
                continue
            if (rel, other) in PENDING:
                seen_pending.add((rel, other))
                continue
            edges[me].setdefault(other, []).append(rel)
    stale = sorted(set(PENDING) - seen_pending) if src.resolve() == DEFAULT_SRC.resolve() else []
    return edges, long_files, stale


def find_cycle(edges):
    """One cycle as a list of modules [a, b, ..., a], or None."""
    state, stack = {}, []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(edges.get(n, {})):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                c = visit(m)
                if c:
                    return c
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(edges):
        if n not in state:
            c = visit(n)
            if c:
                return c
    return None


def layers(edges):
    """Modules in layers, lowest first: each imports only from layers below."""
    done, out = set(), []
    while len(done) < len(edges):
        layer = sorted(n for n in edges if n not in done and set(edges[n]) & set(edges) <= done)
        if not layer:
            return out  # a cycle: the rest has no order
        out.append(layer)
        done |= set(layer)
    return out


DEFAULT_SRC = Path(__file__).resolve().parent.parent / "rust" / "core" / "src"


def main(argv):
    src = Path(argv[1]) if len(argv) > 1 else DEFAULT_SRC
    if not src.is_dir():
        print(f"layers: no source folder {src}", file=sys.stderr)
        return 2
    edges, long_files, stale = graph(src)
    print(f"module graph of {src} (module -> modules it imports):")
    for n in sorted(edges):
        print(f"  {n:10} -> {', '.join(sorted(edges[n])) or '-'}")
    for (f, m), why in sorted(PENDING.items()):
        if (f, m) not in stale and src.resolve() == DEFAULT_SRC.resolve():
            print(f"  pending: {f} -> {m} ({why})")
    cycle = find_cycle(edges)
    if not cycle:
        print("layers, low to high: " + " | ".join(", ".join(layer) for layer in layers(edges)))
    sys.stdout.flush()
    ok = True
    if cycle:
        ok = False
        print("layers: import cycle: " + " -> ".join(cycle), file=sys.stderr)
        for a, b in zip(cycle, cycle[1:]):
            print(f"  {a} -> {b}: {', '.join(edges[a][b])}", file=sys.stderr)
    for f, n in long_files:
        ok = False
        print(f"layers: {f} has {n} lines (most {MAX_LINES})", file=sys.stderr)
    for f, m in stale:
        ok = False
        print(f"layers: pending edge {f} -> {m} no longer occurs; drop it from PENDING", file=sys.stderr)
    if ok:
        print("layers: no cycle, no file over", MAX_LINES, "lines")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
