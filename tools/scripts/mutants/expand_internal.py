# In a scratch tree only (it rewrites sources): write each `internal! { mod X; }`
# as a plain `pub mod X;`, on the same line, so that cargo-mutants (which follows
# `mod` declarations in the source, not macro output) sees the module behind it,
# and its lines keep their numbers. One declaration, not the macro's two cfg'd
# ones: cargo-mutants would list the module's mutants twice.
import re, sys, pathlib
root = pathlib.Path(sys.argv[1])
pat = re.compile(r'^internal! \{ mod (\w+); \}$', re.M)
for p in root.glob('src/**/*.rs'):
    s = p.read_text()
    if not pat.search(s):
        continue
    p.write_text(pat.sub(lambda m: f'#[allow(unreachable_pub)] pub mod {m[1]};', s))
    print('expanded', p)
