#!/usr/bin/env bash
# The C++ layout (.clang-format) with Debian's clang-format-14, on every tracked C++ file.
#   scripts/format.sh           reformats the files in place
#   scripts/format.sh check     changes nothing; lists each file that differs and fails (CI runs this)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/install_packages.sh
install_packages format clang-format-14
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.h' | grep -v '^shaders/')
if [[ ${1:-} == check ]]; then
    bad=()
    for f in "${files[@]}"; do
        clang-format-14 --style=file --dry-run -Werror "$f" >/dev/null 2>&1 || bad+=("$f")
    done
    if ((${#bad[@]})); then
        printf 'format: %s differs from .clang-format (bash scripts/format.sh fixes it)\n' "${bad[@]}" >&2
        exit 1
    fi
    echo "format: ok (${#files[@]} files)"
else
    clang-format-14 --style=file -i "${files[@]}"
fi
