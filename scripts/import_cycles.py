#!/usr/bin/env python3
"""Draws the import graph between the files of a Rust crate and finds its cycles.

    scripts/import_cycles.py [SRC_DIR] [--dot OUT.dot]    (default: server/src)

An edge A -> B means a file A names an item of file B: `use crate::b::...`, `use super::...`, or a
path `crate::b::c::Item` in code (comments and strings are ignored). A path resolves to the deepest
file it names (`crate::store::messages::Post` -> store/messages.rs, `crate::tracker::Command` ->
tracker/mod.rs). `mod x;` declarations are containment, not imports, and are not edges; nor are
the imports of a file's unit-test module (`#[cfg(test)] mod tests { use super::*; ... }`). Cycles are
the strongly connected components with more than one file; each is printed with one cycle through
it. Exit status 1 when there is a cycle.
"""

import os
import re
import sys


def strip_comments_and_strings(text):
    out, i, n = [], 0, len(text)
    while i < n:
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            i = n if j < 0 else j + 2
        elif text[i] == '"' or (text[i] == "r" and re.match(r'r#*"', text[i:])):
            m = re.match(r'r(#*)"', text[i:])
            if m:
                end = '"' + m.group(1)
                j = text.find(end, i + len(m.group(0)))
                i = n if j < 0 else j + len(end)
            else:
                j = i + 1
                while j < n and text[j] != '"':
                    j += 2 if text[j] == "\\" else 1
                i = j + 1
            out.append('""')
        elif text[i] == "'" and re.match(r"'(\\.|[^\\'])'", text[i:]):
            i += len(re.match(r"'(\\.|[^\\'])'", text[i:]).group(0))
        else:
            out.append(text[i])
            i += 1
    return "".join(out)


def expand_use(tree):
    """`a::{b, c::{d, e}}` -> ['a::b', 'a::c::d', 'a::c::e']."""
    tree = tree.strip()
    depth, start = 0, None
    for k, ch in enumerate(tree):
        if ch == "{":
            if depth == 0:
                start = k
            depth += 1
        elif ch == "}":
            depth -= 1
    if start is None:
        return [tree.split(" as ")[0].strip()]
    prefix, inner = tree[:start], tree[start + 1 : tree.rfind("}")]
    parts, depth, cur = [], 0, ""
    for ch in inner:
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
            continue
        depth += ch == "{"
        depth -= ch == "}"
        cur += ch
    parts.append(cur)
    out = []
    for p in parts:
        if p.strip():
            for e in expand_use(p):
                out.append(prefix + e if e != "self" else prefix.rstrip(":"))
    return out


def module_of(root, rel):
    """Module path (list) of a file: store/mod.rs -> ['store'], lib.rs -> []."""
    parts = rel[:-3].split(os.sep)
    if parts[-1] in ("mod", "lib", "main"):
        parts = parts[:-1]
    return parts


def file_of(files, segments):
    """The deepest file named by a module path prefix of `segments`."""
    for k in range(len(segments), -1, -1):
        key = tuple(segments[:k])
        if key in files:
            return files[key]
    return None


def graph(root):
    files = {}
    for dirpath, _, names in os.walk(root):
        for name in names:
            if name.endswith(".rs"):
                rel = os.path.relpath(os.path.join(dirpath, name), root)
                files[tuple(module_of(root, rel))] = rel
    edges = {rel: set() for rel in files.values()}
    for mod, rel in files.items():
        code = strip_comments_and_strings(open(os.path.join(root, rel), encoding="utf-8").read())
        # A unit-test module (inline, at the end by convention) imports its own file.
        test = re.search(r"#\[cfg\(test\)\]\s*mod\s+\w+\s*\{", code)
        if test:
            code = code[: test.start()]
        paths = []
        for m in re.finditer(r"\buse\s+([^;]+);", code):
            paths += expand_use(m.group(1))
        paths += re.findall(r"(?:\$?crate|super)(?:::[A-Za-z_][A-Za-z0-9_]*)+", code)
        # A file's own `super` is its module's parent; mod.rs's module is itself.
        here = list(mod) if rel.endswith(("mod.rs", "lib.rs")) else list(mod[:-1]) + [mod[-1]]
        for p in paths:
            p = re.sub(r"\s+", "", p)
            segs = p.split("::")
            if segs[0] in ("crate", "$crate"):
                target = segs[1:]
            elif segs[0] == "super":
                base = list(here[:-1])
                while segs and segs[0] == "super":
                    segs = segs[1:]
                    if segs and segs[0] == "super":
                        base = base[:-1]
                target = base + segs
            else:
                continue
            dest = file_of(files, target)
            if dest and dest != rel:
                edges[rel].add(dest)
    return edges


def strongly_connected(edges):
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(edges):
        if v not in index:
            visit(v)
    return [c for c in out if len(c) > 1]


def one_cycle(edges, comp):
    """A shortest cycle through the first file of a component (breadth-first)."""
    members, start = set(comp), comp[0]
    prev, queue = {start: None}, [start]
    while queue:
        v = queue.pop(0)
        for w in sorted(edges[v]):
            if w == start:
                path = [v]
                while prev[path[-1]] is not None:
                    path.append(prev[path[-1]])
                return list(reversed(path)) + [start]
            if w in members and w not in prev:
                prev[w] = v
                queue.append(w)
    return comp


def main():
    args = sys.argv[1:]
    dot = None
    if "--dot" in args:
        k = args.index("--dot")
        dot = args[k + 1]
        del args[k : k + 2]
    root = args[0] if args else "server/src"
    edges = graph(root)
    n_edges = sum(len(v) for v in edges.values())
    print(f"{root}: {len(edges)} files, {n_edges} import edges")
    if dot:
        with open(dot, "w") as f:
            f.write("digraph imports {\n  rankdir=LR;\n")
            for a in sorted(edges):
                for b in sorted(edges[a]):
                    f.write(f'  "{a}" -> "{b}";\n')
            f.write("}\n")
        print(f"graph written to {dot}")
    cycles = strongly_connected(edges)
    if not cycles:
        print("no import cycle")
        return 0
    for comp in cycles:
        print(f"cycle among {len(comp)} files: {', '.join(comp)}")
        print("  e.g. " + " -> ".join(one_cycle(edges, comp)))
    return 1


if __name__ == "__main__":
    sys.exit(main())
