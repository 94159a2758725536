# Generates the REF table of tests/special_reference.rs (run: python3 erfcx_table.py; needs mpmath).
import mpmath as mp, random
mp.mp.dps = 60
random.seed(20261213)
xs = [0.0, 1e-300, 1e-12, 0.125, 1.0, 3.999, 4.0, 49.999, 50.0, 50.001, 1e3, 1e8, 1e100, 1e200]
xs += [round(random.uniform(0, 12), 6) for _ in range(150)]
xs += [float('%.6g' % 10**random.uniform(-12, 0)) for _ in range(40)]
xs += [float('%.6g' % 10**random.uniform(1.08, 200)) for _ in range(60)]
xs += [round(random.uniform(-26, 0), 6) for _ in range(60)]
xs = sorted(set(xs))
def erfcx(x):
    x = mp.mpf(x)
    if x > 1e5:
        # asymptotic series, error below (2k+1)!!/(2x^2)^(k+1) < 1e-100 here
        y = 1/(2*x*x); s = mp.mpf(0); term = mp.mpf(1)
        for k in range(12):
            s += term; term *= -(2*k+1)*y
        return s/(x*mp.sqrt(mp.pi))
    return mp.exp(x*x)*mp.erfc(x)
print("[")
for x in xs:
    v = erfcx(x)
    print("    (%r, %s, %s)," % (x, mp.nstr(v, 20, min_fixed=-5, max_fixed=5).replace('e', 'e') , mp.nstr(mp.log(v), 20)))
print("]")
print(len(xs))
