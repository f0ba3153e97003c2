"""Re-encode an 8-bit RGB PNG as an indexed (palette) PNG: the 256 most
frequent colours, every other pixel mapped to the nearest of them.

Usage: python3 scripts/png8.py IN.png OUT.png (no dependencies beyond the
standard library; used for the pictures in docs/images/)."""
import sys, zlib, struct
from collections import Counter

def chunks(b):
    i = 8
    while i < len(b):
        n = struct.unpack('>I', b[i:i+4])[0]
        yield b[i+4:i+8], b[i+8:i+8+n]
        i += 12 + n

def unfilter(raw, w, h, bpp):
    stride = w * bpp
    out = bytearray()
    prev = bytearray(stride)
    p = 0
    for _ in range(h):
        f = raw[p]; line = bytearray(raw[p+1:p+1+stride]); p += 1 + stride
        for x in range(stride):
            a = line[x-bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x-bpp] if x >= bpp else 0
            if f == 1: line[x] = (line[x] + a) & 255
            elif f == 2: line[x] = (line[x] + b) & 255
            elif f == 3: line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[x] = (line[x] + pr) & 255
        out += line; prev = line
    return out

src, dst = sys.argv[1], sys.argv[2]
b = open(src, 'rb').read()
idat = b''
for t, d in chunks(b):
    if t == b'IHDR':
        w, h, bd, ct = struct.unpack('>IIBB', d[:10])
        assert bd == 8 and ct in (2, 6)
    if t == b'IDAT':
        idat += d
bpp = 3 if ct == 2 else 4
px = unfilter(zlib.decompress(idat), w, h, bpp)
cols = [bytes(px[i:i+3]) for i in range(0, len(px), bpp)]
freq = Counter(cols)
pal = [c for c, _ in freq.most_common(256)]
index = {c: i for i, c in enumerate(pal)}
def nearest(c):
    return min(range(len(pal)), key=lambda i: sum((pal[i][k] - c[k]) ** 2 for k in range(3)))
cache = {}
rows = bytearray()
for y in range(h):
    rows.append(0)
    for x in range(w):
        c = cols[y * w + x]
        i = index.get(c)
        if i is None:
            i = cache.get(c)
            if i is None:
                i = cache[c] = nearest(c)
        rows.append(i)
def chunk(t, d):
    return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
out = b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 3, 0, 0, 0))
out += chunk(b'PLTE', b''.join(pal)) + chunk(b'IDAT', zlib.compress(bytes(rows), 9)) + chunk(b'IEND', b'')
open(dst, 'wb').write(out)
print(f"{len(freq)} colours -> {len(pal)}; {len(b)} -> {len(out)} bytes")
