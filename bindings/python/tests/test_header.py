"""The ctypes declarations of btr/_native.py against include/btr.h: every function
(name, argument types, result type), every struct the prototypes use and every
constant (status codes, channel kinds, version numbers).

The header is run through the C preprocessor (with two stand-in system headers, so
only btr.h itself is parsed) and parsed by pycparser; the list of functions and
constants is read from it, so a function or constant added to the header fails this
test until _native.py binds it or it is listed in NOT_BOUND below with its reason.

C types are compared as the platform's ABI sees them: `size_t` and `uint64_t` are the
same ctypes type on a 64-bit Linux, so swapping them is only caught on a platform where
they differ. A pointer may be declared as `c_void_p` (an address: opaque handles and the
double arrays the binding passes by address), as `POINTER(T)` of the matching `T`, and a
`char *` as `c_char_p`.
"""

import ctypes
import os
import shutil
import subprocess
from dataclasses import dataclass

import pytest
from pycparser import c_ast, c_generator, c_parser

from btr import _native
from conftest import REPO

HEADER = REPO / "include" / "btr.h"

# Functions and constants of btr.h that the binding deliberately does not declare, and why.
NOT_BOUND = {
    "BTR_VERSION_PATCH": "the binding works with every patch release of its major.minor "
                         "(ABI_VERSION); btr.version() reports the patch of the loaded library",
}

# What each C scalar type is in ctypes on this platform.
SCALARS = {
    "void": None,
    "char": ctypes.c_char,
    "signed char": ctypes.c_byte,
    "unsigned char": ctypes.c_ubyte,
    "_Bool": ctypes.c_bool,
    "bool": ctypes.c_bool,
    "short": ctypes.c_short,
    "unsigned short": ctypes.c_ushort,
    "int": ctypes.c_int,
    "unsigned int": ctypes.c_uint,
    "long": ctypes.c_long,
    "unsigned long": ctypes.c_ulong,
    "long long": ctypes.c_longlong,
    "unsigned long long": ctypes.c_ulonglong,
    "float": ctypes.c_float,
    "double": ctypes.c_double,
    "size_t": ctypes.c_size_t,
    "ptrdiff_t": ctypes.c_ssize_t,
    "intptr_t": ctypes.c_ssize_t,
    "uintptr_t": ctypes.c_size_t,
    "int8_t": ctypes.c_int8,
    "uint8_t": ctypes.c_uint8,
    "int16_t": ctypes.c_int16,
    "uint16_t": ctypes.c_uint16,
    "int32_t": ctypes.c_int32,
    "uint32_t": ctypes.c_uint32,
    "int64_t": ctypes.c_int64,
    "uint64_t": ctypes.c_uint64,
}

# Stand-ins for the two system headers btr.h includes: the typedef names are kept as
# names (pycparser sees `size_t`, not `unsigned long`) and mapped by SCALARS.
SYSTEM_HEADERS = {
    "stddef.h": "typedef int size_t; typedef int ptrdiff_t;\n#define NULL ((void *)0)\n",
    "stdint.h": "".join(f"typedef int {name};\n" for name in SCALARS if name.endswith("_t")
                        and name not in ("size_t", "ptrdiff_t")),
}


@dataclass
class Header:
    functions: dict  # name -> c_ast.FuncDecl
    structs: dict  # name -> list of field Decls (None for an opaque struct)
    typedefs: dict  # name -> c_ast type node
    constants: dict  # name -> int


def _preprocessor():
    for name in (os.environ.get("CPP"), "cpp", "gcc", "cc"):
        if name and shutil.which(name.split()[0]):
            return name.split() + (["-E"] if not name.startswith("cpp") else [])
    pytest.fail("a C preprocessor (cpp, gcc or cc) is needed to read btr.h")


def parse_header(text, workdir):
    """The functions, structs, typedefs and #define constants of a btr.h text."""
    workdir.mkdir(parents=True, exist_ok=True)
    for name, content in SYSTEM_HEADERS.items():
        (workdir / name).write_text(content)
    header = workdir / "btr.h"
    header.write_text(text)
    cpp = _preprocessor() + ["-P", "-nostdinc", "-undef", "-std=c11", "-I", str(workdir)]
    code = subprocess.run(cpp + [str(header)], capture_output=True, text=True, check=True).stdout
    macros = subprocess.run(cpp + ["-dM", str(header)], capture_output=True, text=True, check=True).stdout

    # Only what btr.h itself declares (the stand-in typedefs are SCALARS).
    ast = c_parser.CParser().parse(code, filename=str(HEADER))
    functions, structs, typedefs = {}, {}, {}

    def note_struct(node):
        if isinstance(node, c_ast.Struct) and node.name:
            if node.decls is not None or node.name not in structs:
                structs[node.name] = node.decls

    for node in ast.ext:
        if isinstance(node, c_ast.Typedef):
            if node.name not in SCALARS:
                typedefs[node.name] = node.type
            note_struct(node.type.type if isinstance(node.type, c_ast.TypeDecl) else node.type)
        elif isinstance(node, c_ast.Decl):
            if isinstance(node.type, c_ast.FuncDecl):
                functions[node.name] = node.type
            else:
                note_struct(node.type)

    constants = {}
    for line in macros.splitlines():
        parts = line.split(None, 2)
        if len(parts) < 2 or not parts[1].startswith("BTR_") or "(" in parts[1]:
            continue
        if len(parts) == 2:  # the include guard
            continue
        value = parts[2].strip()
        try:
            constants[parts[1]] = int(value.strip("()"), 0)
        except ValueError:
            constants[parts[1]] = value  # not a number: reported as unbound or different
    return Header(functions, structs, typedefs, constants)


def _c_text(node):
    """A declaration or type as C text (for messages)."""
    return c_generator.CGenerator().visit(node).strip()


def _ctypes_name(t):
    return "None" if t is None else getattr(t, "__name__", repr(t))


class Comparison:
    def __init__(self, header):
        self.header = header

    def resolve(self, node):
        """A C type node reduced to ("scalar", name) / ("pointer", inner) / ("struct", name)."""
        if isinstance(node, c_ast.Typename) or isinstance(node, c_ast.Decl):
            return self.resolve(node.type)
        if isinstance(node, c_ast.PtrDecl):
            return ("pointer", self.resolve(node.type))
        if isinstance(node, c_ast.ArrayDecl):
            return ("pointer", self.resolve(node.type))
        if isinstance(node, c_ast.TypeDecl):
            return self.resolve(node.type)
        if isinstance(node, c_ast.Struct):
            return ("struct", node.name)
        if isinstance(node, c_ast.IdentifierType):
            name = " ".join(node.names)
            if name in self.header.typedefs:
                return self.resolve(self.header.typedefs[name])
            return ("scalar", name)
        if isinstance(node, c_ast.FuncDecl):
            return ("function", _c_text(node))
        raise AssertionError(f"btr.h: a type this test cannot read: {_c_text(node)}")

    def mismatch(self, c_type, py_type, where):
        """None if the ctypes type fits the C type, else what differs."""
        kind, inner = c_type
        if kind == "scalar":
            if inner not in SCALARS:
                return f"{where}: btr.h uses the type {inner!r}, which this test does not know"
            want = SCALARS[inner]
            if py_type is not want:
                return f"{where}: btr.h has {inner} ({_ctypes_name(want)}), _native.py has {_ctypes_name(py_type)}"
            return None
        if kind == "pointer":
            if py_type is ctypes.c_void_p:
                return None
            if inner == ("scalar", "char") and py_type is ctypes.c_char_p:
                return None
            pointee = getattr(py_type, "_type_", None)
            if isinstance(py_type, type) and issubclass(py_type, ctypes._Pointer) and pointee is not None:
                return self.mismatch(inner, pointee, f"{where} (pointee)")
            return f"{where}: btr.h has a pointer, _native.py has {_ctypes_name(py_type)}"
        if kind == "struct":
            fields = self.header.structs.get(inner)
            if fields is None:
                return f"{where}: struct {inner} is opaque in btr.h, _native.py has {_ctypes_name(py_type)}"
            if not (isinstance(py_type, type) and issubclass(py_type, ctypes.Structure)):
                return f"{where}: btr.h has struct {inner}, _native.py has {_ctypes_name(py_type)}"
            return self.struct_mismatch(inner, fields, py_type)
        return f"{where}: btr.h has {inner}, which the binding cannot declare"

    def struct_mismatch(self, name, fields, py_struct):
        py_fields = list(py_struct._fields_)
        if len(py_fields) != len(fields):
            return (f"struct {name}: btr.h has {len(fields)} fields "
                    f"({', '.join(f.name for f in fields)}), {py_struct.__name__} has {len(py_fields)} "
                    f"({', '.join(f[0] for f in py_fields)})")
        for index, (c_field, (py_name, py_type, *_)) in enumerate(zip(fields, py_fields)):
            where = f"struct {name} field {index} ({_c_text(c_field)})"
            if c_field.name != py_name:
                return f"{where}: named {c_field.name!r} in btr.h, {py_name!r} in {py_struct.__name__}"
            problem = self.mismatch(self.resolve(c_field), py_type, where)
            if problem:
                return problem
        return None

    def function_differences(self, prototypes):
        differences = []
        for name, declaration in self.header.functions.items():
            if not name.startswith("btr_"):
                continue
            if name not in prototypes:
                if name not in NOT_BOUND:
                    differences.append(f"{name}: declared in btr.h, missing from _native._PROTOTYPES "
                                       f"(bind it, or list it in NOT_BOUND with the reason)")
                continue
            result, arguments = prototypes[name]
            c_arguments = list(declaration.args.params) if declaration.args else []
            if len(c_arguments) == 1 and self.resolve(c_arguments[0]) == ("scalar", "void"):
                c_arguments = []
            problem = self.mismatch(self.resolve(declaration.type), result, f"{name}: result")
            if problem:
                differences.append(problem)
            if len(c_arguments) != len(arguments):
                differences.append(f"{name}: btr.h has {len(c_arguments)} arguments "
                                   f"({', '.join(_c_text(a) for a in c_arguments) or 'void'}), "
                                   f"_native.py has {len(arguments)}")
                continue
            for index, (c_argument, py_type) in enumerate(zip(c_arguments, arguments)):
                problem = self.mismatch(self.resolve(c_argument), py_type,
                                        f"{name}: argument {index + 1} ({_c_text(c_argument)})")
                if problem:
                    differences.append(problem)
        for name in prototypes:
            if name not in self.header.functions:
                differences.append(f"{name}: declared in _native._PROTOTYPES, not in btr.h")
        for name in NOT_BOUND:
            if name in prototypes:
                differences.append(f"{name}: listed in NOT_BOUND but bound in _native.py")
            elif name not in self.header.functions and name not in self.header.constants:
                differences.append(f"{name}: listed in NOT_BOUND but not in btr.h any more")
        return differences


def python_constants(native):
    """The header constants as the binding has them, by their btr.h names."""
    constants = {f"BTR_{status.name}": int(status) for status in native.Status}
    constants.update({f"BTR_{name}": getattr(native, name) for name in dir(native) if name.startswith(("CHANNEL_", "PARAM_", "TUNE_"))})
    constants["BTR_VERSION_MAJOR"], constants["BTR_VERSION_MINOR"] = native.ABI_VERSION
    return constants


def constant_differences(header, bound):
    differences = []
    for name, value in header.constants.items():
        if name in NOT_BOUND:
            continue
        if name not in bound:
            differences.append(f"{name} = {value}: defined in btr.h, missing from _native.py "
                               f"(bind it, or list it in NOT_BOUND with the reason)")
        elif bound[name] != value:
            differences.append(f"{name}: btr.h has {value}, _native.py has {bound[name]}")
    for name, value in bound.items():
        if name not in header.constants:
            differences.append(f"{name} = {value}: in _native.py, not defined in btr.h")
    return differences


@pytest.fixture(scope="module")
def header(tmp_path_factory):
    return parse_header(HEADER.read_text(), tmp_path_factory.mktemp("header"))


def test_the_header_is_read(header):
    # The reading itself: the functions and constants every version of btr.h has.
    assert {"btr_version", "btr_replay_step", "btr_model_free"} <= set(header.functions)
    assert header.constants["BTR_OK"] == 0 and header.constants["BTR_ERROR_NULL_ARGUMENT"] == -1
    assert header.structs["btr_model"] is None and header.structs["btr_channel"]


def test_every_function_of_the_header_has_the_same_prototype_in_python(header):
    differences = Comparison(header).function_differences(_native._PROTOTYPES)
    assert not differences, "_native.py differs from btr.h:\n  " + "\n  ".join(differences)


def test_every_constant_of_the_header_has_the_same_value_in_python(header):
    differences = constant_differences(header, python_constants(_native))
    assert not differences, "_native.py differs from btr.h:\n  " + "\n  ".join(differences)


# The comparison on altered copies of the header and of the prototypes: each kind of
# drift is reported, naming the function or constant.

def _altered(tmp_path, old, new):
    text = HEADER.read_text()
    assert old in text, f"btr.h no longer contains {old!r}: update this test"
    return parse_header(text.replace(old, new, 1), tmp_path)


def test_a_new_function_in_the_header_is_reported(tmp_path):
    header = _altered(tmp_path, "void btr_replay_free(struct btr_replay *replay);",
                      "void btr_replay_free(struct btr_replay *replay);\n"
                      "double btr_replay_entropy(const struct btr_replay *replay);")
    differences = Comparison(header).function_differences(_native._PROTOTYPES)
    assert len(differences) == 1 and differences[0].startswith("btr_replay_entropy: declared in btr.h")


def test_a_changed_argument_type_is_reported(tmp_path):
    header = _altered(tmp_path, "btr_status btr_model_set_param(struct btr_model *model, const char *name, double value);",
                      "btr_status btr_model_set_param(struct btr_model *model, const char *name, int32_t value);")
    differences = Comparison(header).function_differences(_native._PROTOTYPES)
    assert differences == ["btr_model_set_param: argument 3 (int32_t value): btr.h has int32_t (c_int), "
                           "_native.py has c_double"]


def test_a_changed_result_and_an_added_argument_are_reported(header):
    prototypes = dict(_native._PROTOTYPES)
    prototypes["btr_replay_finished"] = (ctypes.c_double, prototypes["btr_replay_finished"][1])
    prototypes["btr_replay_reset"] = (prototypes["btr_replay_reset"][0], [ctypes.c_void_p, ctypes.c_size_t])
    prototypes["btr_replay_entropy"] = (ctypes.c_double, [ctypes.c_void_p])
    differences = Comparison(header).function_differences(prototypes)
    assert any(d.startswith("btr_replay_finished: result: btr.h has int") for d in differences)
    assert any(d.startswith("btr_replay_reset: btr.h has 1 arguments") for d in differences)
    assert "btr_replay_entropy: declared in _native._PROTOTYPES, not in btr.h" in differences
    assert len(differences) == 3


def test_a_changed_struct_field_is_reported(tmp_path):
    header = _altered(tmp_path, "  double sigma;", "  float sigma;")
    differences = Comparison(header).function_differences(_native._PROTOTYPES)
    assert differences and all("struct btr_channel field 4 (float sigma)" in d for d in differences)


def test_a_changed_or_new_constant_is_reported(tmp_path):
    header = _altered(tmp_path, "#define BTR_ERROR_PANIC -8", "#define BTR_ERROR_PANIC -9\n#define BTR_ERROR_BUSY -10")
    differences = constant_differences(header, python_constants(_native))
    assert sorted(differences) == sorted([
        "BTR_ERROR_PANIC: btr.h has -9, _native.py has -8",
        "BTR_ERROR_BUSY = -10: defined in btr.h, missing from _native.py "
        "(bind it, or list it in NOT_BOUND with the reason)",
    ])
