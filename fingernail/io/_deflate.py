"""Huffman-only DEFLATE (RFC 1951) compiled with numba, for :func:`fingernail.io.images.write_image`.

Why: zlib's Huffman-only mode (what the PNG writer used) runs at ≈ 60 MB/s, 10 ms for a
512×384 RGB frame — a third of a simulated session's run time. Camera frames are noise
at the pixel level, so string matching buys little; coding each byte of the "up"-filtered
rows with a per-band dynamic Huffman code (what zlib's Huffman-only mode does too) gives
the same size at ≈ 5× the speed. The output is a standard zlib stream that any PNG reader
decodes; the tests decode it with zlib and OpenCV.

Format per block (RFC 1951 §3.2.7): 257 literal/length codes (bytes + end of block), two
1-bit distance codes (never used: zlib also sends two, see its trees.c), code lengths sent
with the code-length code without run-length symbols.
"""

from __future__ import annotations

import zlib

import numpy as np
from numba import njit

_CL_ORDER = np.array([16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15], np.int64)


@njit(cache=True)
def _sort_by(keys, items):
    """Sort ``items`` in place by ``keys[items]`` (shell sort: a few hundred symbols; compiles fast,
    unlike ``np.argsort``)."""
    n = items.shape[0]
    gap = 1
    while gap < n // 3:
        gap = 3 * gap + 1
    while gap > 0:
        for i in range(gap, n):
            it = items[i]
            k = keys[it]
            j = i
            while j >= gap and keys[items[j - gap]] > k:
                items[j] = items[j - gap]
                j -= gap
            items[j] = it
        gap //= 3


@njit(cache=True)
def _code_lengths(freq, max_len):
    """Huffman code lengths (≤ ``max_len``) for ``freq``; at least two symbols get a code."""
    n = freq.shape[0]
    f = freq.copy()
    m = 0
    for s in range(n):
        if f[s] > 0:
            m += 1
    for s in range(n):                   # a code needs two symbols (zlib forces this too)
        if m >= 2:
            break
        if f[s] == 0:
            f[s] = 1
            m += 1
    lengths = np.zeros(n, np.int64)
    while True:
        syms = np.empty(m, np.int64)             # used symbols, by ascending frequency
        j = 0
        for s in range(n):
            if f[s] > 0:
                syms[j] = s
                j += 1
        _sort_by(f, syms)
        w = np.empty(2 * m - 1, np.int64)
        parent = np.empty(2 * m - 1, np.int64)
        for i in range(m):
            w[i] = f[syms[i]]
        leaf, node = 0, m                        # heads of the leaf and internal-node queues
        for nxt in range(m, 2 * m - 1):
            if leaf < m and (node >= nxt or w[leaf] <= w[node]):
                a = leaf
                leaf += 1
            else:
                a = node
                node += 1
            if leaf < m and (node >= nxt or w[leaf] <= w[node]):
                b = leaf
                leaf += 1
            else:
                b = node
                node += 1
            w[nxt] = w[a] + w[b]
            parent[a] = nxt
            parent[b] = nxt
        depth = np.zeros(2 * m - 1, np.int64)
        longest = 0
        for i in range(2 * m - 3, -1, -1):
            depth[i] = depth[parent[i]] + 1
            if i < m and depth[i] > longest:
                longest = depth[i]
        if longest <= max_len:
            for i in range(m):
                lengths[syms[i]] = depth[i]
            return lengths
        for s in range(n):                       # too long: flatten the statistics and retry
            if f[s] > 0:
                f[s] = (f[s] + 1) // 2


@njit(cache=True)
def _canonical(lengths):
    """Canonical codes (RFC 1951 §3.2.2), bit-reversed for LSB-first output."""
    n = lengths.shape[0]
    count = np.zeros(16, np.int64)
    for s in range(n):
        count[lengths[s]] += 1
    count[0] = 0
    nxt = np.zeros(16, np.int64)
    code = 0
    for b in range(1, 16):
        code = (code + count[b - 1]) << 1
        nxt[b] = code
    rev = np.zeros(n, np.int64)
    for s in range(n):
        L = lengths[s]
        if L:
            c = nxt[L]
            nxt[L] += 1
            r = 0
            for _ in range(L):
                r = (r << 1) | (c & 1)
                c >>= 1
            rev[s] = r
    return rev


@njit(cache=True)
def _put(out, state, code, length):
    """Append ``length`` bits of ``code`` (LSB first) to 64-bit words ``out``; ``state`` = [buf, nbits, words]."""
    buf, nb = state[0], state[1]
    buf |= code << nb
    if nb + length >= 64:
        out[state[2]] = buf
        state[2] += 1
        buf = code >> (np.uint64(64) - nb)
        nb = nb + length - np.uint64(64)
    else:
        nb += length
    state[0], state[1] = buf, nb


@njit(cache=True)
def _deflate(data, block, out):
    """Huffman-only DEFLATE of ``data`` (uint8) in blocks of ``block`` bytes into the 64-bit
    words ``out`` (little-endian bit order); returns the number of bytes written."""
    n = data.shape[0]
    state = np.zeros(3, np.uint64)               # bit buffer, bits in it, words written
    start = 0
    while True:
        stop = min(start + block, n)
        h4 = np.zeros((4, 257), np.int64)       # four histograms: no store-to-load stalls on runs
        i = start
        while i + 4 <= stop:
            h4[0, data[i]] += 1
            h4[1, data[i + 1]] += 1
            h4[2, data[i + 2]] += 1
            h4[3, data[i + 3]] += 1
            i += 4
        for j in range(i, stop):
            h4[0, data[j]] += 1
        freq = np.empty(257, np.int64)
        for s in range(256):
            freq[s] = h4[0, s] + h4[1, s] + h4[2, s] + h4[3, s]
        freq[256] = 1
        ll = _code_lengths(freq, 15)
        rev = _canonical(ll)
        llc = np.empty(257, np.uint64)
        llu = np.empty(257, np.uint64)
        for s in range(257):
            llc[s] = rev[s]
            llu[s] = ll[s]
        lens = np.zeros(259, np.int64)
        lens[:257] = ll
        lens[257] = 1
        lens[258] = 1
        clf = np.zeros(19, np.int64)
        for s in range(259):
            clf[lens[s]] += 1
        cl = _code_lengths(clf, 7)
        clc = _canonical(cl)
        hclen = 19
        while hclen > 4 and cl[_CL_ORDER[hclen - 1]] == 0:
            hclen -= 1
        # header: BFINAL, BTYPE = 2 (dynamic), HLIT − 257 = 0, HDIST − 1 = 1, HCLEN − 4, then the
        # code-length code's lengths and the 259 code lengths
        final = 1 if stop == n else 0
        _put(out, state, np.uint64(final | (2 << 1) | (1 << 8) | ((hclen - 4) << 13)), np.uint64(17))
        for k in range(hclen):
            _put(out, state, np.uint64(cl[_CL_ORDER[k]]), np.uint64(3))
        for s in range(259):
            _put(out, state, np.uint64(clc[lens[s]]), np.uint64(cl[lens[s]]))
        # the symbols, with the bit buffer in locals (the hot loop)
        buf, nb, w = state[0], state[1], np.int64(state[2])
        for j in range(start, stop):
            s = data[j]
            code, length = llc[s], llu[s]
            buf |= code << nb
            if nb + length >= 64:
                out[w] = buf
                w += 1
                buf = code >> (np.uint64(64) - nb)
                nb = nb + length - np.uint64(64)
            else:
                nb += length
        state[0], state[1], state[2] = buf, nb, np.uint64(w)
        _put(out, state, llc[256], llu[256])     # end of block
        start = stop
        if final:
            break
    nbytes = int(state[2]) * 8 + (int(state[1]) + 7) // 8
    out[state[2]] = state[0]
    return nbytes


def zlib_compress(data: np.ndarray, block: int = 1 << 15) -> bytes:
    """A zlib stream (RFC 1950) of the bytes of ``data`` (any contiguous array), Huffman-only.

    ``block`` bytes share one Huffman code (zlib's Huffman-only mode adapts about as often).
    """
    raw = np.ascontiguousarray(data).reshape(-1).view(np.uint8)
    out = np.empty(raw.size // 4 + 64 * (raw.size // block + 2), np.uint64)  # ≤ 15 bits a byte + headers
    n = _deflate(raw, block, out)
    adler = zlib.adler32(raw)
    return b"\x78\x01" + out.astype("<u8", copy=False).view(np.uint8)[:n].tobytes() + adler.to_bytes(4, "big")
