#!/usr/bin/env python3
"""Fail if the default build of spillsense needs a system library or a native build tool.

    .ci/no-system-libs.py [--self-test] [CARGO FEATURE ARGS…]

Lists the packages that `cargo test` builds with the default features (`cargo tree -e
normal,build,dev`, host target) and flags each one that

  * declares `links` (it links a native library), unless it is named in ALLOWED_LINKS
    with the reason it needs no system library, or
  * has a build dependency that compiles or finds native code (cmake, pkg-config,
    bindgen, cc, …, see NATIVE_BUILD_HELPERS), unless named in ALLOWED_NATIVE.

highs-sys, for one, declares no `links` but builds HiGHS with cmake and bindgen; the
second rule catches it. Exit status 1 if anything is flagged.

--self-test first checks the checker: in a scratch copy of the manifest, every feature
and plotters' `ttf` font backend switched on must flag highs-sys, the fontconfig and
freetype bindings, and netcdf-sys (when some feature still pulls it in).
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile

# Packages that declare `links` but link no system library.
ALLOWED_LINKS = {
    # `links = "rayon-core"` only makes Cargo refuse two copies of its global thread
    # pool in one binary; no build script, no native code.
    "rayon-core": "declares links only to forbid duplicate global thread pools",
    # Same purpose (one version of the wasm ABI); only used on wasm targets.
    "wasm-bindgen-shared": "declares links only to pin one wasm ABI version",
    # Exposes its version to build scripts of dependents; pure Rust.
    "prettyplease": "declares links only to pass its version to dependents",
}
# Packages allowed to build-depend on a native build helper, with the reason.
ALLOWED_NATIVE = {}
NATIVE_BUILD_HELPERS = {
    "cc", "cmake", "pkg-config", "pkg_config", "system-deps", "metadeps", "bindgen",
    "vcpkg", "autotools", "cxx-build", "nasm-rs", "meson",
}
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cargo(args, manifest):
    cmd = ["cargo", *args, "--manifest-path", manifest]
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.stderr.write(r.stderr)
        raise SystemExit(f"no-system-libs: `{' '.join(cmd)}` failed")
    return r.stdout


def flagged(manifest, feature_args):
    """(packages in the tree, {package: [reasons]})."""
    tree = cargo(["tree", "-e", "normal,build,dev", "--prefix", "none", "-f", "{p}",
                  *feature_args], manifest)
    in_tree = set()
    for line in tree.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[1].startswith("v"):
            in_tree.add((parts[0], parts[1][1:]))
    meta = json.loads(cargo(["metadata", "--format-version", "1", *feature_args],
                            manifest))
    by_id = {p["id"]: p for p in meta["packages"]}
    build_deps = {}
    for node in meta["resolve"]["nodes"]:
        names = set()
        for d in node["deps"]:
            if any(k.get("kind") == "build" for k in d.get("dep_kinds", [])):
                names.add(by_id[d["pkg"]]["name"])
        build_deps[node["id"]] = names
    out = {}
    for p in meta["packages"]:
        if (p["name"], p["version"]) not in in_tree:
            continue
        reasons = []
        if p.get("links") and p["name"] not in ALLOWED_LINKS:
            reasons.append(f"links = \"{p['links']}\"")
        helpers = sorted(build_deps.get(p["id"], set()) & NATIVE_BUILD_HELPERS)
        if helpers and p["name"] not in ALLOWED_NATIVE:
            reasons.append("builds native code with " + ", ".join(helpers))
        if reasons:
            out[f"{p['name']} {p['version']}"] = reasons
    return in_tree, out


def check(manifest, feature_args, quiet=False):
    in_tree, bad = flagged(manifest, feature_args)
    what = " ".join(feature_args) or "default features"
    if not quiet:
        allowed = sorted(n for n, _ in in_tree if n in ALLOWED_LINKS)
        for n in allowed:
            print(f"  allowed: {n} ({ALLOWED_LINKS[n]})")
        for pkg, reasons in sorted(bad.items()):
            print(f"  NATIVE:  {pkg}: {'; '.join(reasons)}")
        print(f"no-system-libs: {len(in_tree)} packages ({what}), "
              f"{len(bad)} needing a system library or native build")
    return bad


def self_test():
    with tempfile.TemporaryDirectory(prefix="no-system-libs-") as tmp:
        for name in ("Cargo.toml", "Cargo.lock"):
            shutil.copy(os.path.join(ROOT, name), tmp)
        for name in ("src", "benches", "tests", "examples", "assets"):
            if os.path.exists(os.path.join(ROOT, name)):
                os.symlink(os.path.join(ROOT, name), os.path.join(tmp, name))
        manifest = os.path.join(tmp, "Cargo.toml")
        bad = check(manifest, ["--all-features", "--features", "plotters/ttf"], quiet=True)
        names = {k.split()[0] for k in bad}
        meta = json.loads(cargo(["metadata", "--format-version", "1", "--all-features"],
                                manifest))
        want = {"highs-sys", "yeslogic-fontconfig-sys", "freetype-sys"}
        if any(p["name"] == "netcdf-sys" for p in meta["packages"]):
            want.add("netcdf-sys")
        missing = want - names
        if missing:
            raise SystemExit(f"no-system-libs self-test: not flagged: {sorted(missing)}")
        print(f"no-system-libs self-test: all features + plotters/ttf flag "
              f"{', '.join(sorted(want))} (of {len(bad)} flagged)")


def main():
    args = sys.argv[1:]
    if args[:1] == ["--self-test"]:
        self_test()
        args = args[1:]
    bad = check(os.path.join(ROOT, "Cargo.toml"), args)
    if bad:
        print("no-system-libs: the build above needs system libraries or native tools; "
              "keep such dependencies behind opt-in features", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
