# In a scratch tree only: write out `internal! { mod X; }` as the two cfg'd
# declarations the macro expands to, so cargo-mutants (which follows `mod`
# declarations in the source, not macro output) sees the modules behind it.
import re, sys, pathlib
root = pathlib.Path(sys.argv[1])
pat = re.compile(r'^internal! \{ mod (\w+); \}$', re.M)
for p in root.glob('src/**/*.rs'):
    s = p.read_text()
    if not pat.search(s):
        continue
    s = pat.sub(lambda m: f'#[cfg(feature = "internals")] pub mod {m[1]}; '
                          f'#[cfg(not(feature = "internals"))] #[allow(dead_code, unreachable_pub)] pub(crate) mod {m[1]};', s)
    p.write_text(s)
    print('expanded', p)
