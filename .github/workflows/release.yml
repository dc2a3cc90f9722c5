# Release: the wheels that install without Rust (abi3: one per platform serves CPython >= 3.10)
# and the sdist, built by the same `make wheel` as on a developer's machine (maturin; on Linux
# zig links against glibc 2.17 for the manylinux2014 tag), smoke-tested in a fresh virtual
# environment without cargo on its PATH, and published to PyPI on a version tag.
name: release

on:
  push:
    tags: ["v*"]
  workflow_dispatch:

jobs:
  wheels:
    name: wheel ${{ matrix.name }}
    runs-on: ${{ matrix.os }}
    strategy:
      fail-fast: false
      matrix:
        include:
          - { name: linux-x86_64, os: ubuntu-24.04, sdist: "yes" }
          - { name: linux-aarch64, os: ubuntu-24.04-arm, sdist: "" }
          - { name: macos-x86_64, os: macos-15-intel, sdist: "" }
          - { name: macos-arm64, os: macos-15, sdist: "" }
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          # 3.11 builds; the wheel is then installed into 3.10 and 3.13 as well (abi3).
          python-version: |
            3.10
            3.13
            3.11
      - uses: dtolnay/rust-toolchain@stable
      - name: make wheel
        run: make wheel SDIST=${{ matrix.sdist }}
      - name: install the wheel without Rust and fold
        shell: bash
        run: |
          set -euo pipefail
          wheel=$(ls dist/halffold-*.whl)
          for py in python3.10 python3.13; do
            "$py" -m venv "/tmp/try-$py"
            "/tmp/try-$py/bin/pip" install -q "$wheel"
            # No cargo or rustc on this PATH: the wheel must not need them.
            env PATH="/tmp/try-$py/bin:/usr/bin:/bin" bash -euo pipefail -c '
              if command -v cargo || command -v rustc; then exit 1; fi
              cd "$(mktemp -d)"
              python -m halffold demo --out gifs
              halffold bench --agents triangular --folds train-00 --out smoke --no-plot --quiet'
          done
      - uses: actions/upload-artifact@v4
        with:
          name: dist-${{ matrix.name }}
          path: dist/halffold-*
          if-no-files-found: error

  publish:
    name: publish to PyPI
    needs: wheels
    if: startsWith(github.ref, 'refs/tags/v')
    runs-on: ubuntu-24.04
    environment: pypi
    permissions:
      id-token: write  # trusted publishing: no token stored in the repository
    steps:
      - uses: actions/download-artifact@v4
        with:
          pattern: dist-*
          path: dist
          merge-multiple: true
      - uses: pypa/gh-action-pypi-publish@release/v1
