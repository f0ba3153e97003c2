#!/usr/bin/env python3
"""Check rustdoc's HTML for links that did not become links.

    python3 scripts/check-doc-links.py DOC_DIR CRATE [CRATE ...]

e.g. `cargo doc -p dpend --no-deps && python3 scripts/check-doc-links.py
target/doc dpend`. For every page under DOC_DIR/CRATE it reports

- an intra-doc link rustdoc left as text: "[`name`]" in the source comes out
  as "[<code>name</code>]" when rustdoc resolved the name but knows no page
  for it (an item of a crate whose documentation is not in DOC_DIR, e.g.
  under `cargo doc --no-deps`), and `-D warnings` does not catch that;
- a relative link to a page that does not exist.

Rustdoc's sidebar link "All Items" of a crate re-exported inline as a module
(`#[doc(inline)] pub use other_crate as module;`) points to an `all.html`
that rustdoc does not write; those links are not reported.

Exit status 1 if anything was found, 0 otherwise.
"""

import html
import os
import re
import sys

LITERAL = re.compile(r"\[<code>[^<]*</code>\](?![(\[])|\[`[^`\]]*`\](?![(\[])")
HREF = re.compile(r'(id="all-types" )?href="([^"#:?]+)(?:#[^"]*)?"')


def main(argv):
    if len(argv) < 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    root, crates = argv[1], argv[2:]
    literal, missing, pages = [], {}, 0
    for crate in crates:
        top = os.path.join(root, crate)
        if not os.path.isdir(top):
            print(f"no documentation at {top}", file=sys.stderr)
            return 2
        for folder, _, files in os.walk(top):
            for name in files:
                if not name.endswith(".html"):
                    continue
                path = os.path.join(folder, name)
                pages += 1
                with open(path, encoding="utf-8") as f:
                    text = f.read()
                for m in LITERAL.finditer(text):
                    literal.append((os.path.relpath(path, root), html.unescape(m.group(0))))
                for m in HREF.finditer(text):
                    target = html.unescape(m.group(2))
                    if target.startswith("/") or "${" in target:
                        continue
                    full = os.path.normpath(os.path.join(folder, target))
                    if os.path.exists(full):
                        continue
                    if m.group(1) and os.path.basename(full) == "all.html":
                        continue
                    missing.setdefault(os.path.relpath(full, root), os.path.relpath(path, root))
    for page, text in literal:
        print(f"{page}: link left as text: {text}")
    for target, page in sorted(missing.items()):
        print(f"{page}: link to a missing page: {target}")
    print(f"{pages} pages: {len(literal)} links left as text, {len(missing)} missing pages")
    return 1 if literal or missing else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
