"""A throw-away PKI for the TLS tests, made with the ``openssl`` command: a CA, the robot's
certificate, and client certificates signed by it (or by another, untrusted CA)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

OPENSSL = shutil.which("openssl")


def _run(*args: str, cwd: Path) -> None:
    subprocess.run([OPENSSL or "openssl", *args], cwd=cwd, check=True, capture_output=True, timeout=60)


def make_ca(directory: Path, name: str) -> Path:
    _run("req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes", "-days", "2",
         "-subj", f"/CN={name}", "-keyout", f"{name}.key", "-out", f"{name}.pem",
         "-addext", "basicConstraints=critical,CA:TRUE", "-addext", "keyUsage=critical,keyCertSign,cRLSign",
         cwd=directory)
    return directory / f"{name}.pem"


def make_cert(directory: Path, ca: str, name: str) -> tuple[Path, Path]:
    """A certificate for ``name`` (also valid for 127.0.0.1 and localhost) signed by CA ``ca``."""
    _run("req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes", "-subj", f"/CN={name}",
         "-keyout", f"{name}.key", "-out", f"{name}.csr", cwd=directory)
    ext = directory / f"{name}.ext"
    ext.write_text("subjectAltName=IP:127.0.0.1,DNS:localhost\nextendedKeyUsage=serverAuth,clientAuth\n"
                   "basicConstraints=CA:FALSE\n")
    _run("x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.pem", "-CAkey", f"{ca}.key", "-CAcreateserial",
         "-days", "2", "-extfile", ext.name, "-out", f"{name}.pem", cwd=directory)
    return directory / f"{name}.pem", directory / f"{name}.key"


def tls_config(path: Path, ca: Path, cert: Path, key: Path, *, allowed_names: list[str] | None = None) -> Path:
    """A Zenoh JSON5 config with mutual TLS (and, with ``allowed_names``, access control by certificate name)."""
    config: dict[str, object] = {
        "mode": "peer",
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"tls": {
            "root_ca_certificate": str(ca),
            "listen_private_key": str(key), "listen_certificate": str(cert),
            "connect_private_key": str(key), "connect_certificate": str(cert),
            "enable_mtls": True, "verify_name_on_connect": True,
        }}},
    }
    if allowed_names is not None:
        config["access_control"] = {
            "enabled": True,
            "default_permission": "deny",
            "rules": [{
                "id": "robot-api", "permission": "allow", "flows": ["ingress", "egress"],
                "messages": ["put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
                             "liveliness_token", "declare_liveliness_subscriber", "liveliness_query"],
                "key_exprs": ["mini/**"],
            }],
            "subjects": [{"id": "lab", "cert_common_names": allowed_names}],
            "policies": [{"rules": ["robot-api"], "subjects": ["lab"]}],
        }
    path.write_text(json.dumps(config, indent=2))
    return path
