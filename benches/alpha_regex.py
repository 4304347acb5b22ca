"""The Python peer of `cargo bench -p phalanx-wire --bench decode`: the
regex parser users write for OpenGloves alpha lines, timed on the same
64 lines (five curls and five splays each).

Run: python3 benches/alpha_regex.py
"""
import re
import timeit

KEY = re.compile(rb"(\([A-Z]{2,3}\)|[A-Z])(\d*)")


def lines():
    out = []
    for k in range(64):
        c = lambda f: (k * 37 + f * 611) % 4096
        s = lambda f: (k * 53 + f * 257 + 1500) % 4096
        parts = "".join(f"{'ABCDE'[f]}{c(f)}({'ABCDE'[f]}B){s(f)}" for f in range(5))
        out.append((parts + "\n").encode())
    return out


def decode(line):
    return {key: int(value) for key, value in KEY.findall(line) if value}


def main():
    data = lines()
    first = decode(data[0])
    assert first[b"A"] == 0 and first[b"(AB)"] == 1500, first
    runs = 2000
    best = min(timeit.repeat(lambda: [decode(l) for l in data], number=runs, repeat=5))
    per_line_us = best / runs / len(data) * 1e6
    print(f"python regex: {per_line_us:.2f} us per line ({best / runs * 1e6:.1f} us per 64 lines)")


if __name__ == "__main__":
    main()
