"""The native path: the hydraulic act_dyn as a numba cfunc and the closed loop compiled.

The cfunc reads mjModel/mjData through their pointer fields; the byte offsets of those
fields are found at run time, by locating the arrays the Python bindings expose inside the
structs of a probe model, never hard-coded. The closed loop (:func:`exo.sim.loop.run_steps`) is
compiled unchanged, with the two half-steps bound to MuJoCo's C functions and the
controller step (:func:`exo.controllers.registry.step`) specialised on the type of the
controller's gains, and runs without the GIL, so threads with their own MjData run in
parallel. It runs on borrowed arrays (:func:`_borrowed`): numba's atomic reference counting
of every array use cost half the kernel's own time.

Compiled code is cached on disk in a folder keyed by the sources, the struct offsets and
the versions, so an edit or an upgrade never loads stale machine code. Without numba (or
when it fails) :func:`available` is False and the project runs the Python path. SIGINT and
SIGTERM are held while numba is imported and the callback compiled or loaded
(:mod:`exo.core.held_signals`; the loop's caller holds them for its first call, which
compiles the loop): interrupted half way, numba turns Ctrl-C into an import error and
llvmlite can crash at exit. Compiled code cannot be interrupted anyway: a Ctrl-C lands
when the call returns.
"""

import ctypes
import mmap
import os
import pathlib
import sys

import mujoco
import numpy as np

from exo.core import cache, held_signals, kernel

_KERNEL_PACKAGES = ("exo.controllers", "exo.core", "exo.physics", "exo.sim")
_PROBE_XML = """<mujoco><size nuser_actuator="2"/><worldbody><body><joint name="j"/>
<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody><actuator>
<general joint="j" dyntype="user"/></actuator></mujoco>"""
_MODEL_FIELDS = ("actuator_user", "actuator_ctrlrange", "actuator_actadr", "actuator_actnum")
_DATA_FIELDS = ("ctrl", "act", "act_dot", "actuator_length", "actuator_velocity")
_SCAN_LIMIT = 1 << 24  # bytes: mjData holds large solver statistics before its pointers


def _pointer_offset(struct_address, array_address):
    """Byte offset of the pointer field that holds ``array_address`` in a struct, read a
    memory page at a time: every page read holds some of the struct up to that field, so
    the scan never reads past the struct's last page (a read across it crashed the process
    where the struct ended a mapping)."""
    address = struct_address
    while address - struct_address < _SCAN_LIMIT:
        page_end = (address // mmap.PAGESIZE + 1) * mmap.PAGESIZE
        words = np.frombuffer(ctypes.string_at(address, page_end - address), np.uint64)
        hits = np.flatnonzero(words == array_address)
        if hits.size:
            return address - struct_address + 8 * int(hits[0])
        address = page_end
    raise LookupError(f"no pointer to {array_address:#x} in the struct at {struct_address:#x}")


def struct_offsets():
    """{field: byte offset} of the pointer fields the act_dyn cfunc reads."""
    model = mujoco.MjModel.from_xml_string(_PROBE_XML)
    data = mujoco.MjData(model)
    offsets = {
        f: _pointer_offset(model._address, getattr(model, f).ctypes.data) for f in _MODEL_FIELDS
    }
    offsets |= {
        f: _pointer_offset(data._address, getattr(data, f).ctypes.data) for f in _DATA_FIELDS
    }
    return offsets


OFFSETS = struct_offsets()

try:
    with held_signals.held():
        import numba
        from numba import types
        from numba.core import cgutils
        from numba.core.extending import intrinsic, overload, register_jitable
except Exception as error:  # noqa: BLE001 - any failure means: use the Python path
    numba = None
    UNAVAILABLE_REASON = f"numba could not be imported ({error})"
else:
    UNAVAILABLE_REASON = ""
    kernel.compile_with(register_jitable)
    if not os.environ.get("NUMBA_CACHE_DIR"):
        _key = cache.digest(_KERNEL_PACKAGES, sorted(OFFSETS.items()))
        numba.config.CACHE_DIR = str(cache.root() / _key)

_notified = False


def available():
    """True when the native path can run."""
    return numba is not None and _compiled() is not None


def notify_fallback(stream=sys.stderr):
    """Say once per process why the Python path runs instead of the native one."""
    global _notified
    if not _notified:
        print(f"exo: native path unavailable: {UNAVAILABLE_REASON}; running Python", file=stream)
        _notified = True


if numba is not None:
    import llvmlite.binding

    from exo.controllers import registry
    from exo.physics import actuator
    from exo.sim import loop

    _libraries = sorted(pathlib.Path(mujoco.__file__).parent.glob("libmujoco.so*"))
    llvmlite.binding.load_library_permanently(
        str(_libraries[0]) if _libraries else mujoco._functions.__file__
    )
    # Bound by symbol name, so the compiled loop can be cached on disk.
    _mj_step1 = types.ExternalFunction("mj_step1", types.void(types.intp, types.intp))
    _mj_step2 = types.ExternalFunction("mj_step2", types.void(types.intp, types.intp))
    _mj_step = types.ExternalFunction("mj_step", types.void(types.intp, types.intp))

    def _pointer_field(element_type):
        @intrinsic
        def field(typingctx, struct, offset):
            """The pointer stored at struct + offset, as element_type*."""
            pointer_type = types.CPointer(element_type)
            signature = pointer_type(struct, offset)

            def codegen(context, builder, sig, args):
                address = builder.add(
                    builder.ptrtoint(args[0], context.get_value_type(types.intp)), args[1]
                )
                slot = builder.inttoptr(
                    address, context.get_value_type(types.CPointer(pointer_type))
                )
                return builder.load(slot)

            return signature, codegen

        return field

    _f64_field = _pointer_field(types.float64)
    _i32_field = _pointer_field(types.int32)

    _USER = OFFSETS["actuator_user"]
    _CTRLRANGE = OFFSETS["actuator_ctrlrange"]
    _ACTADR = OFFSETS["actuator_actadr"]
    _ACTNUM = OFFSETS["actuator_actnum"]
    _CTRL = OFFSETS["ctrl"]
    _ACT = OFFSETS["act"]
    _ACT_DOT = OFFSETS["act_dot"]
    _LENGTH = OFFSETS["actuator_length"]
    _VELOCITY = OFFSETS["actuator_velocity"]
    _NUSER = actuator.NUSER  # every model the project builds has this many user values

    def _native_act_dyn(m, d, i):
        """mjcb_act_dyn: the same math as :func:`exo.physics.actuator.python_act_dyn`."""
        ctrlrange = _f64_field(m, _CTRLRANGE)
        valve_current = min(max(_f64_field(d, _CTRL)[i], ctrlrange[2 * i]), ctrlrange[2 * i + 1])
        adr = _i32_field(m, _ACTADR)[i]
        n = _i32_field(m, _ACTNUM)[i]
        act = _f64_field(d, _ACT)
        prm = numba.carray(_f64_field(m, _USER), (_NUSER * (i + 1),))[_NUSER * i :]
        return actuator.hydraulic_rates(
            valve_current, act, _f64_field(d, _ACT_DOT), adr, n, _f64_field(d, _LENGTH)[i],
            _f64_field(d, _VELOCITY)[i], prm,
        )  # fmt: skip

    @overload(loop.physics_step1)
    def _physics_step1(model, data):
        def implementation(model, data):
            _mj_step1(model, data)

        return implementation

    @overload(loop.physics_step2)
    def _physics_step2(model, data):
        def implementation(model, data):
            _mj_step2(model, data)

        return implementation

    def _without_meminfo(context, builder, value_type, value):
        """``value`` with every array in it (at any depth of tuples) lacking its meminfo."""
        if isinstance(value_type, types.Array):
            array = context.make_array(value_type)(context, builder, value)
            array.meminfo = cgutils.get_null_value(array.meminfo.type)
            return array._getvalue()
        if isinstance(value_type, types.BaseTuple):
            for position, element_type in enumerate(value_type):
                element = builder.extract_value(value, position)
                element = _without_meminfo(context, builder, element_type, element)
                value = builder.insert_value(value, element, position)
        return value

    @intrinsic
    def _borrowed(typingctx, value):
        """``value`` (an array, or tuples holding arrays) whose arrays the compiled code
        neither counts references to nor frees: the caller keeps the originals alive. Every
        use of an array in a compiled function otherwise costs an atomic increment and
        decrement of its reference count (NRT_incref/NRT_decref), hundreds per loop step."""

        def codegen(context, builder, signature, args):
            return _without_meminfo(context, builder, signature.args[0], args[0])

        return value(value), codegen

    def _run_borrowed(model, data, qpos, qvel, act, ctrl, sensordata, t, first_step, steps,
                      cfg, state, log, row):  # fmt: skip
        """:func:`exo.sim.loop.run_steps` on borrowed arrays (:func:`_borrowed`)."""
        return loop.run_steps(
            model, data, _borrowed(qpos), _borrowed(qvel), _borrowed(act), _borrowed(ctrl),
            _borrowed(sensordata), t, first_step, steps, _borrowed(cfg), _borrowed(state),
            _borrowed(log), row,
        )  # fmt: skip

    def _record_borrowed(model, data, qpos, qvel, act, ctrl, sensordata, t, first_step, cfg,
                         state, log, row, controls, positions, activations):  # fmt: skip
        """:func:`exo.sim.loop.run_steps` one step at a time on borrowed arrays, keeping
        ``ctrl``, ``qpos`` and ``act`` after each step in the rows of ``controls``,
        ``positions`` and ``activations``; returns as run_steps does."""
        qpos, qvel, act, ctrl = _borrowed(qpos), _borrowed(qvel), _borrowed(act), _borrowed(ctrl)
        sensordata, cfg, state, log = (
            _borrowed(sensordata),
            _borrowed(cfg),
            _borrowed(state),
            _borrowed(log),
        )
        controls, positions = _borrowed(controls), _borrowed(positions)
        activations = _borrowed(activations)
        for k in range(controls.shape[0]):
            one = loop.LoopState(state.controllers, state.noise[k : k + 1], state.last)
            _, row, status = loop.run_steps(
                model, data, qpos, qvel, act, ctrl, sensordata, t, first_step + k, 1, cfg, one,
                log, row,
            )  # fmt: skip
            if status != loop.RUNNING:
                return k, row, status
            controls[k, :] = ctrl
            positions[k, :] = qpos
            activations[k, :] = act
            t += cfg.timestep
        return controls.shape[0], row, loop.RUNNING

    def _replay(model, data, ctrl, controls):
        """mj_step once per row of ``controls``, with ``ctrl`` set to that row first."""
        ctrl = _borrowed(ctrl)
        controls = _borrowed(controls)
        for k in range(controls.shape[0]):
            for i in range(ctrl.shape[0]):
                ctrl[i] = controls[k, i]
            _mj_step(model, data)

    _record = numba.njit(nogil=True, cache=True, error_model="numpy")(_record_borrowed)
    _replay_compiled = numba.njit(nogil=True, cache=True)(_replay)

    @overload(registry.step, inline="always")  # the gains are not copied once more per step
    def _controller_step(gains, state, t, measured, reference, pose):
        step = registry.STEPS[gains.instance_class]

        def implementation(gains, state, t, measured, reference, pose):
            return step(gains, state, t, measured, reference, pose)

        return implementation


_COMPILED = []


def _compiled():
    """(act_dyn ctypes pointer, compiled run_steps), compiled on first use; None on failure."""
    global UNAVAILABLE_REASON
    if not _COMPILED:
        try:
            with held_signals.held():
                act_dyn = numba.cfunc(
                    types.float64(types.voidptr, types.voidptr, types.int32),
                    nogil=True,
                    cache=True,
                )(_native_act_dyn)
            run_steps = numba.njit(nogil=True, cache=True, error_model="numpy")(_run_borrowed)
            _COMPILED.append((act_dyn.ctypes, run_steps))
        except Exception as error:  # noqa: BLE001 - fall back to the Python path
            UNAVAILABLE_REASON = f"numba failed to compile the loop ({error})"
            _COMPILED.append(None)
    return _COMPILED[0]


def act_dyn():
    """The native act_dyn callback (a ctypes function pointer) for mujoco.set_mjcb_act_dyn."""
    return _compiled()[0]


def run_steps(*args):
    """The compiled :func:`exo.sim.loop.run_steps`; model and data are passed as addresses."""
    return _compiled()[1](*args)


def record_steps(*args):
    """:func:`run_steps` one step at a time, keeping ctrl, qpos and act after each (the
    bench's recording of the loop's motion); model and data are passed as addresses."""
    with held_signals.held():
        return _record(*args)


def replay_steps(model, data, controls):
    """mj_step of MjModel ``model`` and MjData ``data`` once per row of ``controls`` (float64
    [steps, nu]), ``data.ctrl`` set to it first, in compiled code (the bench's replay)."""
    with held_signals.held():
        _replay_compiled(model._address, data._address, data.ctrl, controls)
