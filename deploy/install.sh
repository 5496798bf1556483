#!/usr/bin/env bash
# Install Kerberos as a robot daemon: system user, venv, config, systemd units, udev rules.
# Idempotent: run it again after a `git pull` to update the code and the units; it never
# overwrites /etc/kerberos/{robot,router}.toml, users.txt or an installed udev rules file
# (you edit those).
#
#   sudo deploy/install.sh [--prefix DIR] [--confdir DIR] [--unitdir DIR] [--rulesdir DIR] [--dry-run]
#   deploy/install.sh --units-only DESTDIR [--kerberos PATH] [--confdir DIR]
#
# --prefix DIR         the venv (default /opt/kerberos); not under /home, /root, /run/user,
#                      /tmp or /var/tmp, which the unit hides from the daemon
# --confdir DIR        where robot.toml, router.toml and users.txt live (default /etc/kerberos)
# --unitdir DIR        where the units go (default /etc/systemd/system)
# --rulesdir DIR       where the udev rules go (default /etc/udev/rules.d)
# --dry-run            print what would be done, change nothing
# --units-only DESTDIR only render deploy/*.service into DESTDIR, with --kerberos PATH (the
#                      kerberos executable, default PREFIX/bin/kerberos) filled in; no root
#                      needed (tests/deploy/test_units.py uses this)
#
# The files in deploy/ are the source of truth; the units are templates in which
# @KERBEROS@ becomes the kerberos executable and @CONFDIR@ the config directory.
set -euo pipefail
umask 022  # the venv and units must be readable by the kerberos user and by systemd

DEPLOY="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(dirname "$DEPLOY")"
PREFIX=/opt/kerberos
CONFDIR=/etc/kerberos
UNITDIR=/etc/systemd/system
RULESDIR=/etc/udev/rules.d
KERBEROS=""
UNITS_ONLY=""
DRY_RUN=0
USER_NAME=kerberos
USER_GROUPS=video,dialout

die() { echo "install.sh: $*" >&2; exit 1; }

run() {  # a command that changes the system: printed in --dry-run, else run
    if ((DRY_RUN)); then printf '+'; printf ' %q' "$@"; echo; else "$@"; fi
}

while (($#)); do
    case "$1" in
        --prefix) PREFIX="${2:?--prefix needs a directory}"; shift 2 ;;
        --confdir) CONFDIR="${2:?--confdir needs a directory}"; shift 2 ;;
        --unitdir) UNITDIR="${2:?--unitdir needs a directory}"; shift 2 ;;
        --rulesdir) RULESDIR="${2:?--rulesdir needs a directory}"; shift 2 ;;
        --kerberos) KERBEROS="${2:?--kerberos needs a path}"; shift 2 ;;
        --units-only) UNITS_ONLY="${2:?--units-only needs a directory}"; shift 2 ;;
        --dry-run) DRY_RUN=1; shift ;;
        -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
        *) die "unknown option $1 (see --help)" ;;
    esac
done
KERBEROS="${KERBEROS:-$PREFIX/bin/kerberos}"

check_path() {  # an absolute path that can stand unquoted in a unit file
    [[ "$2" == /* ]] || die "$1 must be an absolute path, got '$2'"
    [[ "$2" =~ ^[A-Za-z0-9_./+-]+$ ]] || die "$1 '$2' has characters a unit file would need quoted"
}

render_units() {  # render_units DESTDIR: every deploy/*.service with the paths filled in
    local dest="$1" template out
    check_path "the kerberos executable" "$KERBEROS"
    check_path "--confdir" "$CONFDIR"
    ((DRY_RUN)) || [[ -x "$KERBEROS" ]] || die "$KERBEROS is not an executable"
    run install -d -m 0755 "$dest"
    for template in "$DEPLOY"/*.service; do
        out="$dest/$(basename "$template")"
        if ((DRY_RUN)); then echo "+ render $template -> $out"; continue; fi
        sed -e "s|@KERBEROS@|$KERBEROS|g" -e "s|@CONFDIR@|$CONFDIR|g" "$template" > "$out.tmp"
        if grep -n '@[A-Z_]*@' "$out.tmp" >&2; then
            rm -f "$out.tmp"; die "$template: a placeholder install.sh does not know (above)"
        fi
        mv "$out.tmp" "$out"
        echo "rendered $out"
    done
}

if [[ -n "$UNITS_ONLY" ]]; then
    render_units "$UNITS_ONLY"
    exit 0
fi

((DRY_RUN)) || [[ $EUID -eq 0 ]] || die "run as root (sudo), or use --dry-run / --units-only"
check_path "--prefix" "$PREFIX"
for dir in "$PREFIX" "$CONFDIR"; do
    case "$dir/" in
        /home/*|/root/*|/run/user/*) die "$dir: the unit's ProtectHome= hides it from the daemon" ;;
        /tmp/*|/var/tmp/*) die "$dir: the unit's PrivateTmp= hides it from the daemon" ;;
    esac
done
python3 -c 'import sys; sys.exit(sys.version_info < (3, 11))' || die "Kerberos needs Python 3.11 or newer"

# 1. The system user, in the groups that own the cameras and the serial ports.
if id "$USER_NAME" >/dev/null 2>&1; then
    run usermod --append --groups "$USER_GROUPS" "$USER_NAME"
else
    run useradd --system --user-group --groups "$USER_GROUPS" --home-dir /nonexistent \
        --no-create-home --shell /usr/sbin/nologin --comment "Kerberos goalkeeper" "$USER_NAME"
fi

# 2. The venv, with a copy of this checkout installed (not editable: the daemon must not
#    depend on a working tree, which may well sit in a home directory).
if [[ ! -x "$PREFIX/bin/python" ]]; then
    run python3 -m venv "$PREFIX" || die "python3 -m venv failed (Debian: apt-get install python3-venv)"
fi
run "$PREFIX/bin/python" -m pip install --quiet --upgrade "$REPO"

# 3. The config: created once, readable by the daemon's group only (it may hold credentials).
run install -d -m 0750 -o root -g "$USER_NAME" "$CONFDIR"
for conf in robot.toml router.toml; do
    if [[ -e "$CONFDIR/$conf" ]]; then
        echo "kept $CONFDIR/$conf"
    else
        run install -m 0640 -o root -g "$USER_NAME" "$DEPLOY/$conf" "$CONFDIR/$conf"
    fi
done
# The team's credentials (deploy/users.txt.example shows the form): random passwords, made
# here once, never in the repo. The coach laptop needs the coach's line.
if [[ -e "$CONFDIR/users.txt" ]]; then
    echo "kept $CONFDIR/users.txt"
elif ((DRY_RUN)); then
    echo "+ write $CONFDIR/users.txt (robot and coach, random passwords)"
else
    (umask 0137
     printf 'robot:%s\ncoach:%s\n' "$(head -c 18 /dev/urandom | base64 | tr '+/' '-_')" \
         "$(head -c 18 /dev/urandom | base64 | tr '+/' '-_')" > "$CONFDIR/users.txt")
    chgrp "$USER_NAME" "$CONFDIR/users.txt"
    echo "wrote $CONFDIR/users.txt (give the coach laptop its coach line: docs/deploy.md)"
fi

# 4. The units, rendered with the venv's kerberos.
render_units "$UNITDIR"

# 5. The udev rules: installed once (you fill in your devices' serial numbers there).
if [[ -e "$RULESDIR/99-kerberos.rules" ]]; then
    cmp -s "$DEPLOY/99-kerberos.rules" "$RULESDIR/99-kerberos.rules" \
        || echo "kept $RULESDIR/99-kerberos.rules (differs from deploy/99-kerberos.rules: compare them)"
else
    run install -D -m 0644 "$DEPLOY/99-kerberos.rules" "$RULESDIR/99-kerberos.rules"
fi
if command -v udevadm >/dev/null && [[ -S /run/udev/control ]]; then
    run udevadm control --reload
    run udevadm trigger --subsystem-match=video4linux --subsystem-match=tty
fi

# 6. Tell systemd, if it is running (not in a container or chroot).
if [[ -d /run/systemd/system ]]; then
    run systemctl daemon-reload
else
    echo "systemd is not running here: skipped systemctl daemon-reload"
fi

if ((DRY_RUN)); then echo "dry run: nothing was changed"; exit 0; fi
cat <<EOF

Installed. Next steps:
  1. Fill in your devices in $RULESDIR/99-kerberos.rules (udevadm info -a -n /dev/video0),
     then: udevadm control --reload && udevadm trigger && ls -l /dev/kerberos/
  2. Check $CONFDIR/robot.toml (robot name, listen endpoints, devices).
  3. systemctl enable --now kerberos        (after an update: systemctl restart kerberos)
  4. systemctl status kerberos              (STATUS line: the daemon's health)
     journalctl -u kerberos -f
  5. The coach laptop: the coach line of $CONFDIR/users.txt into its password file
     (deploy/coach.toml), then kerberos coach --config coach.toml
  Optional, a zenoh router for the team network: check $CONFDIR/router.toml, then
     systemctl enable --now kerberos-router
EOF
