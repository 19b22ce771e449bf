"""``kernels.v_retina`` with the lanes' cells loaded by one AVX2 gather per sampling point
(``vpgatherdd``) instead of lane by lane: a variant ``benchmarks/lanes.py`` times
(``retina_gather``), not used by the kernel. The same patterns: a live lane's cell is the
low byte of the aligned 32-bit word that holds it (an aligned word never crosses a page, so
the gather reads no page the raster does not touch), an idle lane's load masked off."""

from __future__ import annotations

from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from evoimrl.lifetime import kernels as K

_I32, _I64, _I8 = ir.IntType(32), ir.IntType(64), ir.IntType(8)
_V4I32 = ir.VectorType(_I32, 4)
_V4I64 = ir.VectorType(_I64, 4)


def _vec(values, t=_V4I32):
    return ir.Constant(t, [ir.Constant(t.element, v) for v in values])


@intrinsic
def v_retina_gather(typingctx, D, raster, ahead, lateral, scale, active):
    if not (K._contiguous(D, ahead, lateral, ndims=(1, 1, 1))
            and K._contiguous(raster, ndims=(2,), dtype=types.uint8)
            and K._number_pairs(scale) and K._integers(active)):
        return None

    def impl(context, builder, sig, args):
        d = K._lane_data(context, builder, sig.args[0], args[0])
        ras = context.make_array(sig.args[1])(context, builder, args[1])
        ahd = context.make_array(sig.args[2])(context, builder, args[2])
        lat = context.make_array(sig.args[3])(context, builder, args[3])
        inv, pad = (context.cast(builder, v, t, types.float64) for v, t in zip(
            cgutils.unpack_tuple(builder, args[4], 2), sig.args[4], strict=True))
        vx, vy, vc, vs = (K._vl(builder, d, off) for off in (K.LN_X, K.LN_Y, K.LN_C, K.LN_S))
        vinv, vpad = K._splat(builder, inv), K._splat(builder, pad)
        row = builder.trunc(cgutils.unpack_tuple(builder, ras.strides, 2)[0], _I32)
        vrow = K._broadcast(builder, row, _V4I32)
        act = builder.trunc(args[5], _I32)
        mask = builder.sext(builder.icmp_unsigned("!=", builder.and_(
            K._broadcast(builder, act, _V4I32), _vec([1, 2, 4, 8])), _vec([0] * 4)), _V4I32)
        addr = builder.ptrtoint(ras.data, _I64)
        low = K._broadcast(builder, builder.trunc(builder.and_(addr, ir.Constant(_I64, 3)),
                                                  _I32), _V4I32)
        base = builder.inttoptr(builder.and_(addr, ir.Constant(_I64, ~3)), _I8.as_pointer())
        gather = cgutils.get_or_insert_function(builder.module, ir.FunctionType(
            _V4I32, [_V4I32, _I8.as_pointer(), _V4I32, _V4I32, _I8]), "llvm.x86.avx2.gather.d.d")
        key = cgutils.alloca_once_value(builder, _vec([0] * 4, _V4I64))
        with cgutils.for_range(builder, cgutils.unpack_tuple(builder, ahd.shape, 1)[0]) as loop:
            j = loop.index
            a = K._splat(builder, builder.load(builder.gep(ahd.data, [j])))
            lt = K._splat(builder, builder.load(builder.gep(lat.data, [j])))
            px = builder.fsub(builder.fadd(vx, builder.fmul(a, vc)), builder.fmul(lt, vs))
            py = builder.fadd(builder.fadd(vy, builder.fmul(a, vs)), builder.fmul(lt, vc))
            ix = builder.fptosi(builder.fadd(builder.fmul(px, vinv), vpad), _V4I32)
            iy = builder.fptosi(builder.fadd(builder.fmul(py, vinv), vpad), _V4I32)
            off = builder.add(builder.add(builder.mul(iy, vrow), ix), low)
            words = builder.call(gather, [_vec([0] * 4), base,
                                          builder.and_(off, _vec([~3] * 4)), mask,
                                          ir.Constant(_I8, 1)])
            bits = builder.and_(builder.lshr(words, builder.shl(builder.and_(
                off, _vec([3] * 4)), _vec([3] * 4))), _vec([7] * 4))
            shift = K._broadcast(builder, builder.mul(j, ir.Constant(_I64, 3)), _V4I64)
            builder.store(builder.or_(builder.load(key), builder.shl(
                builder.zext(bits, _V4I64), shift)), key)
        kv = builder.load(key)
        return context.make_tuple(builder, sig.return_type, [builder.extract_element(
            kv, ir.Constant(_I32, li)) for li in range(4)])
    return types.UniTuple(types.int64, 4)(D, raster, ahead, lateral, scale, active), impl
