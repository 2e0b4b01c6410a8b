"""A digest of a configuration's supports and contacts, written at each settle and checked on replay."""
import hashlib

import numpy as np

VERSION = b"arches-digest-1"


def digest(n_left, n_right, contact_keys) -> str:
    """sha256 (hex, 16 bytes) of n, n_left, n_right and the sorted contact keys, as int64."""
    n_left = np.ascontiguousarray(n_left, dtype="<i8")
    n_right = np.ascontiguousarray(n_right, dtype="<i8")
    keys = np.ascontiguousarray(np.sort(np.asarray(contact_keys, dtype="<i8")))
    h = hashlib.sha256(VERSION)
    h.update(np.int64(len(n_left)).tobytes())
    for a in (n_left, n_right, keys):
        h.update(np.int64(len(a)).tobytes())
        h.update(a.tobytes())
    return h.hexdigest()[:32]
