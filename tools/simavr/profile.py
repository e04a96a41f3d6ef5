#!/usr/bin/env python3
"""Per-function cycle costs from tools/simavr/profile.c's call paths.

Usage: profile.py FIRMWARE.elf STACKS.txt [TOP]
Each PC is expanded into its inline chain with avr-addr2line -i (the image is built with
debug = 2), addresses without line information (avr-libc's float routines) are named from
avr-nm. Prints the inclusive cost of each function (a function counted once per sample even
when it appears at several depths), the self cost of the innermost function, and the
source lines of the firmware crate that spend the most, float calls charged to their call
site. TREE=DEPTH[:MIN] prints the inclusive call tree instead, DEPTH frames below main, the
nodes of at least MIN cycles (default 1000): where a function's cost goes, which the flat
lists do not show when the same routine is reached from several callers."""
import collections
import os
import re
import subprocess
import sys


def symbols(elf):
    out = subprocess.run(["avr-nm", "-n", "-S", "-C", elf], capture_output=True, text=True).stdout
    syms = []
    for line in out.splitlines():
        parts = line.split(maxsplit=3)
        if len(parts) == 4 and parts[2] in "tTwW":
            syms.append((int(parts[0], 16), int(parts[1], 16), parts[3]))
    return syms


def nm_name(syms, pc):
    best = None
    for start, size, name in syms:
        if start <= pc < start + max(size, 2):
            best = name
    return best or f"?{pc:x}"


def short(name):
    if name.startswith("_R"):  # Rust v0 mangling, which avr-addr2line cannot demangle
        return "::".join(v0_idents(name)) or name
    name = re.sub(r"::h[0-9a-f]{16}$", "", name)
    name = re.sub(r"<[^<>]*>", "", name)
    name = re.sub(r"<[^<>]*>", "", name)
    return name


def v0_idents(name):
    """The length-prefixed identifiers of a v0 symbol (crate, modules, types, function),
    skipping crate disambiguators: enough to tell the functions apart."""
    idents, i = [], 2
    while i < len(name):
        m = re.match(r"(\d+)_?", name[i:])
        if not m:
            i += 1
            continue
        n, start = int(m.group(1)), i + m.end()
        ident = name[start:start + n]
        if n and len(ident) == n and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", ident):
            idents.append(ident)
            i = start + n
        else:
            i += m.end()
    return [x for x in idents if x not in ("f", "fE")]


def inline_chains(elf, pcs, syms):
    """pc -> [(function, file:line)] innermost first."""
    text = "\n".join(f"{pc:x}" for pc in pcs)
    out = subprocess.run(
        ["avr-addr2line", "-a", "-f", "-i", "-C", "-e", elf],
        input=text, capture_output=True, text=True,
    ).stdout.splitlines()
    chains, cur, i = {}, None, 0
    while i < len(out):
        line = out[i]
        if re.fullmatch(r"0x[0-9a-f]+", line):
            cur = int(line, 16)
            chains[cur] = []
            i += 1
            continue
        func, loc = line, out[i + 1] if i + 1 < len(out) else "??:0"
        i += 2
        # Without line information (the assembly routines, avr-libc) addr2line names the
        # nearest global symbol before the PC; the symbol table with sizes knows better.
        if func == "??" or loc.startswith("??"):
            func = nm_name(syms, cur)
        chains[cur].append((short(func), re.sub(r"^.*?/firmware/src/", "firmware/", loc)))
    # The outermost frame is the function that holds the PC. Where the line table names
    # another (seen in LTO images: a run of `Firmware::law` under app.rs's line numbers), the
    # symbol table's name is taken for it.
    for pc, chain in chains.items():
        holder = nm_name(syms, pc)
        if chain and not holder.startswith("?") and chain[-1][0] != short(holder):
            chain[-1] = (short(holder), "??")
    return chains


def main():
    elf, path = sys.argv[1], sys.argv[2]
    top = int(sys.argv[3]) if len(sys.argv) > 3 else 40
    # FOCUS=name: only the samples with that function on the stack (e.g. who calls memcpy).
    focus = os.environ.get("FOCUS")
    samples = []
    for line in open(path, errors="replace"):
        m = re.fullmatch(r"([0-9a-f;]+) (\d+)\n?", line)
        if not m:  # simavr's own output (UART echo) shares stdout
            continue
        stack, cycles = m.groups()
        samples.append(([int(p, 16) for p in stack.split(";")], int(cycles)))
    syms = symbols(elf)
    pcs = sorted({p for s, _ in samples for p in s})
    chains = inline_chains(elf, pcs, syms)
    total = sum(c for _, c in samples)
    if os.environ.get("TREE"):
        depth, _, least = os.environ["TREE"].partition(":")
        print_tree(samples, chains, syms, int(depth), int(least or 1000), total)
        return
    inclusive, self_cost, lines = collections.Counter(), collections.Counter(), collections.Counter()
    for stack, cycles in samples:
        frames = []  # outermost first
        for pc in stack:
            frames.extend(reversed(chains.get(pc, [(nm_name(syms, pc), "??")])))
        if focus and not any(focus in f for f, _ in frames):
            continue
        for func in {f for f, _ in frames}:
            inclusive[func] += cycles
        self_cost[frames[-1][0]] += cycles
        firmware_lines = [loc for _, loc in frames if loc.startswith("firmware/")]
        if firmware_lines:
            lines[firmware_lines[-1]] += cycles
    print(f"total {total} cycles")
    for title, counter in (("inclusive", inclusive), ("self", self_cost), ("firmware line", lines)):
        print(f"\n== {title}")
        for name, c in counter.most_common(top):
            print(f"{c:>12} {100 * c / total:6.2f}%  {name}")


def print_tree(samples, chains, syms, depth, least, total):
    """The inclusive cost of each call path (inlined frames expanded, a frame repeated by
    the expansion shown once), indented by depth, children in source order of their names."""
    tree = collections.Counter()
    for stack, cycles in samples:
        names = []
        for pc in stack:
            for func, _ in reversed(chains.get(pc, [(nm_name(syms, pc), "??")])):
                if not names or names[-1] != func:
                    names.append(func)
        for d in range(1, min(depth, len(names)) + 1):
            tree[tuple(names[:d])] += cycles
    print(f"total {total} cycles")
    for path in sorted(tree):
        if tree[path] >= least:
            print(f"{tree[path]:>10}  {'  ' * (len(path) - 1)}{path[-1][:100]}")


if __name__ == "__main__":
    main()
