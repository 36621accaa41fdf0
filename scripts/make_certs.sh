#!/usr/bin/env bash
# A certificate authority and one certificate per identity, for etc/zenoh/secure/ (docs/security.md):
#   scripts/make_certs.sh DIR robot controller [more names...]
# writes DIR/ca.pem, DIR/ca.key and DIR/NAME.pem, DIR/NAME.key with common name "taskqp-NAME", valid
# for 127.0.0.1 and localhost (add your machines' addresses with SAN="IP:192.168.1.10,..." in the
# environment). Keep ca.key off the robot and the controller; never commit any of these files.
set -euo pipefail
dir="$1"
shift
days="${DAYS:-365}"
mkdir -p "$dir"
umask 077
if [ ! -f "$dir/ca.pem" ]; then
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -days "$days" \
    -keyout "$dir/ca.key" -out "$dir/ca.pem" -subj "/CN=taskqp-ca" 2>/dev/null
fi
for name in "$@"; do
  ext="$(mktemp)"
  printf 'subjectAltName=DNS:localhost,IP:127.0.0.1%s\nbasicConstraints=CA:FALSE\nkeyUsage=digitalSignature\nextendedKeyUsage=serverAuth,clientAuth\n' \
    "${SAN:+,$SAN}" >"$ext"
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -keyout "$dir/$name.key" \
    -out "$dir/$name.csr" -subj "/CN=taskqp-$name" 2>/dev/null
  openssl x509 -req -in "$dir/$name.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" -CAcreateserial \
    -days "$days" -out "$dir/$name.pem" -extfile "$ext" 2>/dev/null
  rm -f "$ext" "$dir/$name.csr"
done
