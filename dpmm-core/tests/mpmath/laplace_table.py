# Generates the CASES table of tests/marginal_laplace_reference.rs (python3 laplace_table.py; needs mpmath).
# Last lines: a check of one closed-form coordinate against mp.quad (printed to stderr).
import mpmath as mp, random
mp.mp.dps = 60
random.seed(7)
def f(x): return float('%.6g' % x)
def logq0(mu, q, n, yty, s2, l2):
    s2=mp.mpf(s2); l2=mp.mpf(l2); sig=mp.sqrt(s2); lam=mp.sqrt(l2)
    comps=[-mp.mpf(n)/2*mp.log(2*mp.pi*s2), -mp.mpf(yty)/(2*s2), len(mu)*mp.log(lam/(2*sig))]
    for m,qq in zip(mu,q):
        m=mp.mpf(m); qq=mp.mpf(qq)
        if m == 0:
            comps.append(mp.log(2*sig/lam)); continue
        d=m/s2; e=qq/s2; c=lam/sig
        sq=mp.sqrt(2*d)
        z1=(e+c)/sq; z2=(c-e)/sq
        # erfcx via erfc with big precision; log of sum
        t=mp.exp(z1*z1)*mp.erfc(z1)+mp.exp(z2*z2)*mp.erfc(z2)
        comps.append(mp.log(mp.sqrt(mp.pi/(2*d))*t))
    return mp.fsum(comps), mp.fsum(abs(x) for x in comps)
cases=[]
# (name, mu list, q list, n, yty, s2, l2)
def rnd_case(name, n, pfeat, mu_scale, q_scale, s2, l2, zero=0):
    mu=[f(mu_scale*random.uniform(0.3,2.0)) for _ in range(pfeat)]
    q=[f(q_scale*random.gauss(0,1)) for _ in range(pfeat)]
    for k in range(zero): mu[k]=0.0; q[k]=0.0
    yty=f(sum(qq*qq/m for m,qq in zip(mu,q) if m>0)*1.3 + n*s2)
    cases.append((name,mu,q,n,yty,s2,l2))
rnd_case("typical p71-like", 44, 12, 44.0, 20.0, 0.09, 1.0)
rnd_case("typical, larger noise", 44, 12, 44.0, 20.0, 0.5, 2.0)
rnd_case("strong signal, tiny noise", 200, 8, 200.0, 300.0, 1e-3, 1.0)
rnd_case("n = 1e5, sigma2 = 1e-3", 100000, 6, 1e5, 5e4, 1e-3, 1e-8)
rnd_case("n = 1e5, lambda = 1e3", 100000, 6, 1e5, 5e4, 1.0, 1e6)
rnd_case("tiny eigenvalues, lambda = 1e3", 10, 6, 1e-8, 1e-6, 1.0, 1e6)
rnd_case("tiny eigenvalues, lambda = 1e-4", 10, 6, 1e-8, 1e-6, 1e3, 1e-8)
rnd_case("near-zero arguments", 30, 8, 30.0, 0.5, 1e3, 1e-8)
rnd_case("crossing zero", 30, 10, 3.0, 3.0, 1.0, 4.0)
rnd_case("with null coordinates", 25, 7, 25.0, 10.0, 0.4, 1.5, zero=2)
rnd_case("sigma2 = 1e3, lambda2 = 1e6", 500, 8, 500.0, 100.0, 1e3, 1e6)
rnd_case("zero response", 20, 5, 20.0, 0.0, 0.3, 0.7)
print("const CASES: &[Case] = &[")
for (name,mu,q,n,yty,s2,l2) in cases:
    v,scale=logq0(mu,q,n,yty,s2,l2)
    print("    Case {")
    print('        name: "%s",' % name)
    print("        mu: &[%s]," % ", ".join(repr(float(x)) for x in mu))
    print("        q: &[%s]," % ", ".join(repr(x) for x in q))
    print("        n: %d, yty: %r, sigma2: %r, lambda2: %r," % (n, yty, s2, l2))
    print("        ln_q0: %s, scale: %s," % (mp.nstr(v, 20), mp.nstr(scale, 6)))
    print("    },")
print("];")
# sanity: quad for case 0, coordinate 0
name,mu,q,n,yty,s2,l2=cases[8]
import sys
sig=mp.sqrt(s2); lam=mp.sqrt(l2)
m=mp.mpf(mu[0]); qq=mp.mpf(q[0])
g=lambda x: mp.exp(-m/s2*x*x/2 + qq/s2*x - lam/sig*abs(x))
I=mp.quad(g,[-mp.inf,0,mp.inf])
d=m/s2; e=qq/s2; c=lam/sig; sq=mp.sqrt(2*d); z1=(e+c)/sq; z2=(c-e)/sq
cf=mp.sqrt(mp.pi/(2*d))*(mp.exp(z1*z1)*mp.erfc(z1)+mp.exp(z2*z2)*mp.erfc(z2))
print("// check", mp.nstr(I,25), mp.nstr(cf,25), file=sys.stderr)
