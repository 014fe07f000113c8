"""A pure-Python port of the ``libm`` crate's (version 0.2.16) f64 ``exp``,
``sin`` and ``cos``, the functions the Rust models call, so that a Python
controller computes the same bits as ctrl-proc.

Every function does the same IEEE binary64 operations in the same order as
the crate's source (``src/math/exp.rs``, ``sin.rs``, ``cos.rs``,
``k_sin.rs``, ``k_cos.rs``, ``rem_pio2.rs``, ``rem_pio2_large.rs`` and the
generic ``scalbn`` and ``floor``), as compiled for x86_64: the generic code
path (the crate's ``arch`` module only replaces ``sqrt``/``fma`` there, and
its x87 ``exp`` is for x86 without SSE), no fused multiply-add. Python
floats are binary64 with correctly rounded ``+ - * /`` and CPython neither
fuses nor reassociates, so the results agree bit for bit
(tests/test_libm.py checks a fixture made by the crate itself).

The ``force_eval!`` statements of the source only raise floating-point
flags; they do not change a value and are left out. Unlike ``math``, these
functions never raise: ``exp`` overflows to ``inf``, ``sin``/``cos`` of an
infinity are NaN, NaN propagates, as in Rust.
"""

import math
import struct

__all__ = ["exp", "sin", "cos"]

_D = struct.Struct("<d")
_Q = struct.Struct("<Q")
_pack_d = _D.pack
_unpack_d = _D.unpack
_pack_q = _Q.pack
_unpack_q = _Q.unpack


def _from_bits(b):
    """The f64 of the 64 bits ``b`` (``f64::from_bits``)."""
    return _unpack_d(_pack_q(b))[0]


def _floor(x):
    """``floor`` (exact); used only on finite values."""
    return float(math.floor(x))


def _scalbn(x, n):
    """x * 2^n without a spurious overflow or double rounding
    (libm's ``generic::scalbn`` for f64)."""
    if n > 1023:
        x *= _X1P1023
        n -= 1023
        if n > 1023:
            x *= _X1P1023
            n -= 1023
            if n > 1023:
                n = 1023
    elif n < -1022:
        # mul = 2^-1022 * 2^53, add = 1022 - 53
        x *= _X1P_969
        n += 969
        if n < -1022:
            x *= _X1P_969
            n += 969
            if n < -1022:
                n = -1022
    return x * _POW2[n + 1022]  # from_parts(false, EXP_BIAS + n, 0)


_POW2 = tuple(_from_bits((1023 + n) << 52) for n in range(-1022, 1024))  # 2^n, normal n
_X1P1023 = _from_bits(0x7FE0000000000000)  # 2^1023
_X1P_969 = _from_bits(0x0010000000000000) * _from_bits(0x4340000000000000)  # 2^-1022 * 2^53


# ---------------------------------------------------------------- exp.rs

_HALF = (0.5, -0.5)
_LN2HI = 6.93147180369123816490e-01  # 0x3fe62e42, 0xfee00000
_LN2LO = 1.90821492927058770002e-10  # 0x3dea39ef, 0x35793c76
_INVLN2 = 1.44269504088896338700e00  # 0x3ff71547, 0x652b82fe
_P1 = 1.66666666666666019037e-01  # 0x3FC55555, 0x5555553E
_P2 = -2.77777777770155933842e-03  # 0xBF66C16C, 0x16BEBD93
_P3 = 6.61375632143793436117e-05  # 0x3F11566A, 0xAF25DE2C
_P4 = -1.65339022054652515390e-06  # 0xBEBBBD41, 0xC5D26BF1
_P5 = 4.13813679705723846039e-08  # 0x3E663769, 0x72BEA4D0


def exp(x):
    """e^x (libm 0.2.16 ``exp``, f64); ``inf`` above about 709.78, 0 below
    about -745.13, NaN for NaN."""
    x = float(x)
    hx = _unpack_q(_pack_d(x))[0] >> 32
    sign = hx >> 31
    hx &= 0x7FFFFFFF  # high word of |x|

    # special cases
    if hx >= 0x4086232B:  # |x| >= 708.39...
        if x != x:
            return x
        if x > 709.782712893383973096:
            # overflow if x != inf
            return x * _X1P1023
        if x < -708.39641853226410622:
            # underflow if x != -inf (force_eval only raises flags)
            if x < -745.13321910194110842:
                return 0.0

    # argument reduction
    if hx > 0x3FD62E42:  # |x| > 0.5 ln2
        if hx >= 0x3FF0A2B2:  # |x| >= 1.5 ln2
            k = int(_INVLN2 * x + _HALF[sign])  # `as i32`: truncation, |value| < 1100
        else:
            k = 1 - sign - sign
        kf = float(k)
        hi = x - kf * _LN2HI  # k*ln2hi is exact here
        lo = kf * _LN2LO
        x = hi - lo
    elif hx > 0x3E300000:  # |x| > 2**-28
        k = 0
        hi = x
        lo = 0.0
    else:
        # inexact if x != 0
        return 1.0 + x

    # x is now in primary range
    xx = x * x
    c = x - xx * (_P1 + xx * (_P2 + xx * (_P3 + xx * (_P4 + xx * _P5))))
    y = 1.0 + (x * c / (2.0 - c) - lo + hi)
    if k == 0:
        return y
    return _scalbn(y, k)


# -------------------------------------------------------------- k_sin.rs

_S1 = -1.66666666666666324348e-01  # 0xBFC55555, 0x55555549
_S2 = 8.33333333332248946124e-03  # 0x3F811111, 0x1110F8A6
_S3 = -1.98412698298579493134e-04  # 0xBF2A01A0, 0x19C161D5
_S4 = 2.75573137070700676789e-06  # 0x3EC71DE3, 0x57B1FE7D
_S5 = -2.50507602534068634195e-08  # 0xBE5AE5E6, 0x8A2B9CEB
_S6 = 1.58969099521155010221e-10  # 0x3DE5D93A, 0x5ACFD57C


def _k_sin(x, y, iy):
    """sin(x + y) on [-pi/4, pi/4], y the tail of x; iy == 0 when y is 0."""
    z = x * x
    w = z * z
    r = _S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)
    v = z * x
    if iy == 0:
        return x + v * (_S1 + z * r)
    return x - ((z * (0.5 * y - v * r) - y) - v * _S1)


# -------------------------------------------------------------- k_cos.rs

_C1 = 4.16666666666666019037e-02  # 0x3FA55555, 0x5555554C
_C2 = -1.38888888888741095749e-03  # 0xBF56C16C, 0x16C15177
_C3 = 2.48015872894767294178e-05  # 0x3EFA01A0, 0x19CB1590
_C4 = -2.75573143513906633035e-07  # 0xBE927E4F, 0x809C52AD
_C5 = 2.08757232129817482790e-09  # 0x3E21EE9E, 0xBDB4B1C4
_C6 = -1.13596475577881948265e-11  # 0xBDA8FAE9, 0xBE8838D4


def _k_cos(x, y):
    """cos(x + y) on [-pi/4, pi/4], y the tail of x."""
    z = x * x
    w = z * z
    r = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


# ----------------------------------------------------------- rem_pio2.rs

_EPS = 2.2204460492503131e-16
_TO_INT = 1.5 / _EPS
_INV_PIO2 = 6.36619772367581382433e-01  # 0x3FE45F30, 0x6DC9C883
_PIO2_1 = 1.57079632673412561417e00  # 0x3FF921FB, 0x54400000
_PIO2_1T = 6.07710050650619224932e-11  # 0x3DD0B461, 0x1A626331
_PIO2_2 = 6.07710050630396597660e-11  # 0x3DD0B461, 0x1A600000
_PIO2_2T = 2.02226624879595063154e-21  # 0x3BA3198A, 0x2E037073
_PIO2_3 = 2.02226624871116645580e-21  # 0x3BA3198A, 0x2E000000
_PIO2_3T = 8.47842766036889956997e-32  # 0x397B839A, 0x252049C1
_X1P24 = _from_bits(0x4170000000000000)  # 2^24
_X1P_24 = _from_bits(0x3E70000000000000)  # 2^-24


def _next_round(r, f_n, head, tail):
    """One more round of the reduction of r by f_n pi/2, whose next bits are
    head + tail: (r, w, y0) as musl's rounds 2 and 3 leave them."""
    t = r
    w = f_n * head
    r = t - w
    w = f_n * tail - ((t - r) - w)
    return r, w, r - w


def _medium(x, ix):
    """rem_pio2 for |x| < 2^20 pi/2 (and near multiples of pi/2)."""
    # rint(x/(pi/2)), assume round-to-nearest
    tmp = x * _INV_PIO2 + _TO_INT
    f_n = tmp - _TO_INT
    n = int(f_n)
    r = x - f_n * _PIO2_1
    w = f_n * _PIO2_1T  # 1st round, good to 85 bits
    y0 = r - w
    ey = (_unpack_q(_pack_d(y0))[0] >> 52) & 0x7FF
    ex = ix >> 20
    if ex - ey > 16:
        r, w, y0 = _next_round(r, f_n, _PIO2_2, _PIO2_2T)  # 2nd round, good to 118 bits
        ey = (_unpack_q(_pack_d(y0))[0] >> 52) & 0x7FF
        if ex - ey > 49:
            # 3rd round, good to 151 bits, covers all cases
            r, w, y0 = _next_round(r, f_n, _PIO2_3, _PIO2_3T)
    y1 = (r - y0) - w
    return n, y0, y1


def _near(x, k):
    """(k, y0, y1) for x near k pi/2, |k| <= 4 (one round, 85 bits)."""
    z = x - k * _PIO2_1
    y0 = z - k * _PIO2_1T
    y1 = (z - y0) - k * _PIO2_1T
    return k, y0, y1


def _rem_pio2(x):
    """(n, y0, y1) with x - n pi/2 = y0 + y1, |y0| <= pi/4 about."""
    bits = _unpack_q(_pack_d(x))[0]
    sign = bits >> 63
    ix = (bits >> 32) & 0x7FFFFFFF

    # Near k pi/2 with |k| <= 4: one round good to 85 bits. musl writes each
    # k out (x - 2*pio2_1, x + 2*pio2_1, ...); k * _PIO2_1 rounds alike, and
    # x - (-a) is x + a exactly, so one helper gives the same bits.
    s = -1 if sign else 1
    if ix <= 0x400F6A7A:  # |x| ~<= 5pi/4
        if (ix & 0xFFFFF) == 0x921FB:  # |x| ~= pi/2 or 2pi/2
            return _medium(x, ix)  # cancellation -- use medium case
        if ix <= 0x4002D97C:  # |x| ~<= 3pi/4
            return _near(x, s)
        return _near(x, 2 * s)
    if ix <= 0x401C463B:  # |x| ~<= 9pi/4
        if ix <= 0x4015FDBC:  # |x| ~<= 7pi/4
            if ix == 0x4012D97C:  # |x| ~= 3pi/2
                return _medium(x, ix)
            return _near(x, 3 * s)
        if ix == 0x401921FB:  # |x| ~= 4pi/2
            return _medium(x, ix)
        return _near(x, 4 * s)
    if ix < 0x413921FB:  # |x| ~< 2^20*(pi/2), medium size
        return _medium(x, ix)
    # all other (large) arguments
    if ix >= 0x7FF00000:  # x is inf or NaN
        y0 = x - x
        return 0, y0, y0
    # set z = scalbn(|x|, -ilogb(x) + 23)
    ui = bits & ((~1 & 0xFFFFFFFFFFFFFFFF) >> 12)
    ui |= (0x3FF + 23) << 52
    z = _from_bits(ui)
    tx = [0.0, 0.0, 0.0]
    for i in range(2):
        tx[i] = float(int(z))  # `z as i32 as f64`, 2^23 <= z < 2^24 or a 24-bit chunk
        z = (z - tx[i]) * _X1P24
    tx[2] = z
    # skip zero terms, first term is non-zero
    i = 2
    while i != 0 and tx[i] == 0.0:
        i -= 1
    ty = [0.0, 0.0, 0.0]
    n = _rem_pio2_large(tx[: i + 1], ty, (ix >> 20) - (0x3FF + 23), 1)
    if sign != 0:
        return -n, -ty[0], -ty[1]
    return n, ty[0], ty[1]


# ----------------------------------------------------- rem_pio2_large.rs

_INIT_JK = (3, 4, 4, 6)

# 2/pi in 24-bit chunks after the binary point (IPIO2, 690 entries as in the
# crate's 64-bit table), six hex digits each.
_IPIO2_HEX = """
A2F9836E4E441529FC2757D1F534DDC0DB6295993C439041FE5163ABDEBBC561B7246E3A
424DD2E006492EEA09D1921CFE1DEB1CB129A73EE88235F52EBB4484E99C7026B45F7E41
3991D639835339F49C845F8BBDF9283B1FF897FFDE05980FEF2F118B5A0A6D1F6D367ECF
27CB09B74F463F669E5FEA2D7527BAC7EBE5F17B3D0739F78A5292EA6BFB5FB11F8D5D08
56033046FC7B6BABF0CFBC209AF4361DA9E391615EE61B086599855F14A068408DFFD880
4D73273106061556CA73A8C960E27BC08C6B47C419C367CDDCE8092A8359C4768B961CA6
DDAF44D15719053EA5FF07053F7E33E832C2DE4F98327DBBC33D26EF6B1E5EF89F3A1F35
CAF27F1D87F121907C7C246AFA6ED5772D30433B15C614B59D19C3C2C4AD414D2C5D000C
467D862D71E39AC69B0062337CD2B497A7B4D55537F63ED71810A3FC764D2A9D64ABD770
F87C6357B07AE715175649C0D9D63B3884A7CB2324778AD623545AB91F001B0AF1DFCE19
FF319F6A1E6661579947FBACD87F7EB7652289E83260BFE6CDC4EF09366CD43F5DD7DE16
DE3B58929BDE2822D2E886284D58E232CAC616E308CB7DE050C017A71DF35BE01834132E
6212830148835B8EF57FB0ADF2E91E434A48D36710D8DDAA425FAECE616AA4280AB499D3
F2A6067F775C83C2A3883C6178738A5A8CAFBDD76F63A62DCBBFF4EF818D67C12645CA55
36D9CAD2A8288D61C277C9121426049B4612C459C444C5C891B24DF31700AD43D4E54929
10D5FDFCBE00CC941EEECE70F53E1380F1ECC3E7B328F8C79405933E71C1B3092EF3450B
9C12887B20AB9FB52EC292472F327B6D550C90A7721FE76B96CB314A1679E2794189DFF4
9794E884E6E29731996BED88365F5F0EFDBBB49A486CA467427271325D8DB8159F09E5BC
25318D3974F71C0530010C0D68084B58EE2C90AA4702E77424D6BDA67DF772486EEF169F
A6948EF691B45153D1F20ACF3398207E4BF56863B25F3EDD035D407F8985295255C06437
10D86D324832754C5BD4714E6E5445C1090B69F52AD566149D072750045DDB3BB4C576EA
17F9877D6B49BA271D296996ACCCC65414AD6AE29089D98850722CBEA4049407777030F3
27FC00A871EA49C2663DE06483DD97973FA3FD94438C860DDE41319D39928C70DDE7B717
3BDF082B3715A0805C93805A921110D8E80FAF806C4BFFDB0F903876185915A562BBCB61
B989C7BD401004F2D2277549F6B6EBBB22DBAA140A2F2689768364333B091A940EAA3A51
C2A31DAEEDAF12265C4DC26D9C7A2D9756C0833F03F6F0098C402B99316D07B43915200C
5BC3D8C492F54BADC6A5CA4ECD37A736A9E69492AB6842DDDE6319EF8C76528B6837DBFC
ABA1AE3115DFA1AE00DAFB0C664D64B705ED306529BF56573AFF47B9F96AF3BE75DF9328
3080ABF68C6615CB040622FA1DE4D9A4B33D8F1B5709CD36E9424EA4BE13B523331AAAF0
A8654FA5C1D20F3F0BCD785B76F923048B7B72178953A6C6E26E6F00EBEF584A9BB7DAC4
BA66AACFCF761D02D12DF1B1C1998C77ADC3DA4886A05DF7F480C62FF0AC9AECDDBC5C3F
6DDED01FC790B6DB2A3A25A39AAF009353AD0457B6B42D297E804BA707DA0EAA76A1597B
2A12162DB7DCFDE5FAFEDB89FDBE896C76E4FCA90670803E156E85FF87FD073E28336761
86182AEABD4DAFE7B36E6D8F3967955BBF3148D78416DF30432DC7356125CE70C9B8CB30
FD6CBFA200A4E46C05A0DD5A476F21D21262845CB9496170E0566B015299375550B7D51E
C4F1335F6E13E4305DA92E85C3B21D3632A1A4B708D4B1EA21F716E4698F77FF2780030C
2D408DA0CD4F99A520D3A2B30A5D2F42F9B4CBDA11D0BE7DC1DB9BBD17AB81A2CA5C6A08
17552E550027F0147F8607E1640B148D4196DEBE872AFDDAB6256B34897BFEF3059EBFB9
4F6A68A82A4A5AC44FBCF82D985AD795C7F48D4D0DA63A205F57A4B13F149538800120CC
86DD71B6DEC9F560BF11654D6B0701ACB08CD0C0B24855510EFB1EC372953B06A33540C0
7BDC06CC45E0FA294EC8CAD641F3E8DE647CD8649B31BED9C397A4D45877C5E36913DAF0
3C3ABA4618465F7555F5BDD2C6926E5D2EACED440E423E1C87C461E9FD29F3D6E7CA7C22
35916FC5E0088DD7FFE26A6EC6FDB0C10893745D7CB2AD6B9D6ECD7B723E6A11C6A9CFF7
DF7329BAC9B55100B70DB2E224BA74607DE58AD8742C150D0C188194667E162901767A9F
BEFDFDEF4556367ED913D9ECB9BA8BFC97C427A831C36EF136C59456A8D8B5A8B40ECCCF
2D891234576F89562CE3CE99B920D6AA5E6B9C2A3ECC5F114A0BFDFBF4E16D3B8E2C86E2
84D4E9A9B4FCD1EEEFC9352E61392F442138C8D91B0AFC816A4AFBD81C2F84B4538C994E
CC2254DC552AD6C6C096190BB8701A649569605A26EE523F0F117F11B5F4F5CBFC2DBC34
EEBC34CC5DE8605EDD9B8E67EF3392B817C99B5861BC57E1C68351103ED84871DDDD1C2D
A118AF462C21D7F359987AD9C0549EFA864FFC0656AE79E536228922AD38DC9367AAE855
3826829BE7CAA40D51B133990ED7A9480569F0B265A7887F974C8836D1F9B392214A827B
21CF98DC9F405547DC3A74E142EB67DF9DFE5FD45EA4677B7AACBAA2F65523882B55BA41
086E59862A21834739E6E389D49EE540FB49E956FFCA0F1C8A59C52BFA94C5C1D3CFC50F
AE5ADB86C5476243853B862194792C8761107B4C2A1A2C8012BF43902688893C78E4C4A8
7BDBE5C23AC4EAF4268A67F7BF920D2BA365B1933D0B7CBDDC51A463DD27DDE16919949A
9529A828CE68B4ED09209F44CA984E638270237C7E32B90F8EF5A7E7561408F1212A9DB5
4D7E6F5119A5ABF9B5D6DF8261DD960236169F3AC4A1A2836DED727A8D39A9B8825C326B
5B2746ED34007700D255F4FC4D59018071E0
"""
_IPIO2_HEX = "".join(_IPIO2_HEX.split())
_IPIO2 = tuple(int(_IPIO2_HEX[i : i + 6], 16) for i in range(0, len(_IPIO2_HEX), 6))

_PIO2 = (
    1.57079625129699707031e00,  # 0x3FF921FB, 0x40000000
    7.54978941586159635335e-08,  # 0x3E74442D, 0x00000000
    5.39030252995776476554e-15,  # 0x3CF84698, 0x80000000
    3.28200341580791294123e-22,  # 0x3B78CC51, 0x60000000
    1.27065575308067607349e-29,  # 0x39F01B83, 0x80000000
    1.22933308981111328932e-36,  # 0x387A2520, 0x40000000
    2.73370053816464559624e-44,  # 0x36E38222, 0x80000000
    2.16741683877804819444e-51,  # 0x3569F31D, 0x00000000
)


def _rem_pio2_large(x, y, e0, prec):
    """The last three bits of N, y = x 2^e0 - N pi/2 into y[0] (+ y[1]);
    x: 24-bit chunks of a positive value (k_rem_pio2.c)."""
    jk = _INIT_JK[prec]
    jp = jk
    f = [0.0] * 20
    fq = [0.0] * 20
    q = [0.0] * 20
    iq = [0] * 20

    # determine jx, jv, q0, note that 3 > q0
    jx = len(x) - 1
    jv = int((e0 - 3) / 24)  # Rust integer division truncates toward zero
    if jv < 0:
        jv = 0
    q0 = e0 - 24 * (jv + 1)

    # set up f[0] to f[jx+jk] where f[jx+jk] = ipio2[jv+jk]
    j = jv - jx
    m = jx + jk
    for i in range(m + 1):
        f[i] = 0.0 if j < 0 else float(_IPIO2[j])
        j += 1

    # compute q[0], q[1], ... q[jk]
    for i in range(jk + 1):
        fw = 0.0
        for j in range(jx + 1):
            fw += x[j] * f[jx + i - j]
        q[i] = fw

    jz = jk
    while True:  # 'recompute
        # distill q[] into iq[] reversingly
        i = 0
        z = q[jz]
        for j in range(jz, 0, -1):
            fw = float(int(_X1P_24 * z))
            iq[i] = int(z - _X1P24 * fw)
            z = q[j - 1] + fw
            i += 1

        # compute n
        z = _scalbn(z, q0)  # actual value of z
        z -= 8.0 * _floor(z * 0.125)  # trim off integer >= 8
        n = int(z)
        z -= float(n)
        ih = 0
        if q0 > 0:
            # need iq[jz-1] to determine n
            i = iq[jz - 1] >> (24 - q0)
            n += i
            iq[jz - 1] -= i << (24 - q0)
            ih = iq[jz - 1] >> (23 - q0)
        elif q0 == 0:
            ih = iq[jz - 1] >> 23
        elif z >= 0.5:
            ih = 2

        if ih > 0:  # q > 0.5
            n += 1
            carry = 0
            for i in range(jz):  # compute 1-q
                j = iq[i]
                if carry == 0:
                    if j != 0:
                        carry = 1
                        iq[i] = 0x1000000 - j
                else:
                    iq[i] = 0xFFFFFF - j
            if q0 > 0:  # rare case: chance is 1 in 12
                if q0 == 1:
                    iq[jz - 1] &= 0x7FFFFF
                elif q0 == 2:
                    iq[jz - 1] &= 0x3FFFFF
            if ih == 2:
                z = 1.0 - z
                if carry != 0:
                    z -= _scalbn(1.0, q0)

        # check if recomputation is needed
        if z == 0.0:
            j = 0
            for i in range(jz - 1, jk - 1, -1):
                j |= iq[i]
            if j == 0:  # need recomputation
                k = 1
                while iq[jk - k] == 0:
                    k += 1  # k = no. of terms needed
                for i in range(jz + 1, jz + k + 1):  # add q[jz+1] to q[jz+k]
                    f[jx + i] = float(_IPIO2[jv + i])
                    fw = 0.0
                    for j in range(jx + 1):
                        fw += x[j] * f[jx + i - j]
                    q[i] = fw
                jz += k
                continue
        break

    # chop off zero terms
    if z == 0.0:
        jz -= 1
        q0 -= 24
        while iq[jz] == 0:
            jz -= 1
            q0 -= 24
    else:
        # break z into 24-bit if necessary
        z = _scalbn(z, -q0)
        if z >= _X1P24:
            fw = float(int(_X1P_24 * z))
            iq[jz] = int(z - _X1P24 * fw)
            jz += 1
            q0 += 24
            iq[jz] = int(fw)
        else:
            iq[jz] = int(z)

    # convert integer "bit" chunk to floating-point value
    fw = _scalbn(1.0, q0)
    for i in range(jz, -1, -1):
        q[i] = fw * float(iq[i])
        fw *= _X1P_24

    # compute PIo2[0,...,jp]*q[jz,...,0]
    for i in range(jz, -1, -1):
        fw = 0.0
        k = 0
        while k <= jp and k <= jz - i:
            fw += _PIO2[k] * q[i + k]
            k += 1
        fq[jz - i] = fw

    # compress fq[] into y[] (prec 1: 53 bits; the only precision sin/cos use)
    if prec in (1, 2):
        fw = 0.0
        for i in range(jz, -1, -1):
            fw += fq[i]
        y[0] = fw if ih == 0 else -fw
        fw = fq[0] - fw
        for i in range(1, jz + 1):
            fw += fq[i]
        y[1] = fw if ih == 0 else -fw
    else:
        raise ValueError("_rem_pio2_large: only prec 1 or 2 is ported")
    return n & 7


# ------------------------------------------------------- sin.rs, cos.rs


def sin(x):
    """sin(x), x in radians (libm 0.2.16 ``sin``, f64); NaN for +-inf, NaN."""
    x = float(x)
    ix = (_unpack_q(_pack_d(x))[0] >> 32) & 0x7FFFFFFF

    if ix <= 0x3FE921FB:  # |x| ~< pi/4
        if ix < 0x3E500000:  # |x| < 2**-26
            return x  # (force_eval raises inexact/underflow only)
        return _k_sin(x, 0.0, 0)

    if ix >= 0x7FF00000:  # sin(Inf or NaN) is NaN
        return x - x

    # argument reduction needed
    n, y0, y1 = _rem_pio2(x)
    n &= 3
    if n == 0:
        return _k_sin(y0, y1, 1)
    if n == 1:
        return _k_cos(y0, y1)
    if n == 2:
        return -_k_sin(y0, y1, 1)
    return -_k_cos(y0, y1)


def cos(x):
    """cos(x), x in radians (libm 0.2.16 ``cos``, f64); NaN for +-inf, NaN."""
    x = float(x)
    ix = (_unpack_q(_pack_d(x))[0] >> 32) & 0x7FFFFFFF

    if ix <= 0x3FE921FB:  # |x| ~< pi/4
        if ix < 0x3E46A09E:  # |x| < 2**-27 * sqrt(2)
            if int(x) == 0:  # `x as i32 == 0`: always, here (raises inexact)
                return 1.0
        return _k_cos(x, 0.0)

    if ix >= 0x7FF00000:  # cos(Inf or NaN) is NaN
        return x - x

    # argument reduction needed
    n, y0, y1 = _rem_pio2(x)
    n &= 3
    if n == 0:
        return _k_cos(y0, y1)
    if n == 1:
        return -_k_sin(y0, y1, 1)
    if n == 2:
        return -_k_cos(y0, y1)
    return _k_sin(y0, y1, 1)
