# Shared by setup.sh, test.sh and demo.sh: find interpreters, build virtual environments.
# shellcheck shell=bash

find_python() {
    # find_python 3.11 -> path of a working python3.11 (PATH, pyenv, /usr/bin), or exit with a clear message
    local want="$1" cand
    for cand in "python$want" "$HOME/.pyenv/versions/$want"*/bin/"python$want" "/usr/local/bin/python$want" "/usr/bin/python$want"; do
        if [ -n "$cand" ] && "$cand" -c "import sys; sys.exit(0 if '%d.%d' % sys.version_info[:2] == '$want' else 1)" >/dev/null 2>&1; then
            command -v "$cand" 2>/dev/null || echo "$cand"
            return 0
        fi
    done
    # pyenv installs are reachable through PYENV_VERSION even when no shim is active
    if command -v pyenv >/dev/null 2>&1; then
        local ver
        ver=$(pyenv versions --bare 2>/dev/null | grep -E "^$want(\.|$)" | tail -n 1)
        if [ -n "$ver" ]; then
            echo "$(pyenv root)/versions/$ver/bin/python$want"
            return 0
        fi
    fi
    echo "error: Python $want not found; install it (e.g. 'pyenv install $want' or 'apt-get install python$want python$want-venv')" >&2
    return 1
}

stamp_of() {
    # a hash of the files that decide what a venv holds
    cat pyproject.toml constraints/*.txt scripts/_env.sh 2>/dev/null | sha256sum | cut -c1-16
}

need_free_space() {
    # need_free_space DIR GB : fail with a clear message when the file system that will hold DIR has less than GB free
    local dir="$1" gb="$2" probe avail_kb
    probe="$dir"
    while [ ! -e "$probe" ]; do probe=$(dirname "$probe"); done
    avail_kb=$(df -Pk "$probe" | awk 'NR == 2 { print $4 }')
    if [ -n "$avail_kb" ] && [ "$avail_kb" -lt $((gb * 1024 * 1024)) ]; then
        echo "error: installing into $dir needs about $gb GB free (the packages and pip's download cache), but only" \
            "$((avail_kb / 1024)) MB are free on the disk holding $probe; free some space (e.g. 'pip cache purge'," \
            "old outputs/) and run again" >&2
        return 1
    fi
}

pip_quiet() {
    # pip_quiet DIR PIP_ARGS... : pip install into DIR's venv; setuptools' notice that an editable install of a package whose
    # folder is the working directory (this repository's layout, on purpose) may shadow imports is left out of the log
    local dir="$1"
    shift
    PYTHONWARNINGS="ignore:Editable installation" "$dir/bin/python" -m pip install --quiet "$@"
}

make_venv() {
    # make_venv DIR GB PYTHON PIP_ARGS... : create DIR if needed, install unless its stamp is current (GB: the space a
    # fresh install needs)
    local dir="$1" gb="$2" py="$3"
    shift 3
    local stamp
    stamp="$(stamp_of)-$(echo "$*" | sha256sum | cut -c1-8)"
    if [ -f "$dir/.bingrasp-stamp" ] && [ "$(cat "$dir/.bingrasp-stamp")" = "$stamp" ] && "$dir/bin/python" -c "import bingrasp" >/dev/null 2>&1; then
        echo "[setup] $dir is up to date"
        return 0
    fi
    if [ ! -x "$dir/bin/python" ]; then  # a fresh install; an update of an existing one needs far less
        need_free_space "$dir" "$gb"
    fi
    echo "[setup] installing into $dir ($("$py" --version 2>&1))"
    [ -x "$dir/bin/python" ] || "$py" -m venv "$dir"
    "$dir/bin/python" -m pip install --quiet --upgrade "pip>=24" >/dev/null
    pip_quiet "$dir" "$@"
    echo "$stamp" > "$dir/.bingrasp-stamp"
}

setup_main_venv() {
    local py
    py=$(find_python 3.11)
    make_venv .venv 12 "$py" -c constraints/py311.txt -e ".[all]"
}

setup_compat_venvs() {
    # Blender 4.2 LTS (Python 3.11, numpy 1.26) and the newest bpy (Python 3.13, numpy 2):
    # only bpy, numpy and the test runner, so the add-on is proven to need nothing else.
    local py311 py313
    py311=$(find_python 3.11)
    py313=$(find_python 3.13)
    make_venv .venv-bpy42 4 "$py311" "bpy==4.2.23" "numpy==1.26.4" "pytest==9.2.0" "pytest-timeout==2.4.0" "jsonschema==4.26.0"
    pip_quiet .venv-bpy42 --no-deps -e .
    make_venv .venv-bpy52 4 "$py313" "bpy==5.2.3" "pytest==9.2.0" "pytest-timeout==2.4.0" "jsonschema==4.26.0"
    pip_quiet .venv-bpy52 --no-deps -e .
}
