"""Names a spec may not give its controller, because of what syncgen generates from the name.

`name: foo` writes `foo.h`, `foo.c`, `foo_sim.c`, `foo.mk` and a CMake target `foo` (and `foo_sim`).
- A header named like a standard or system header shadows it: with `-I generated/stdio`, every
  `#include <stdio.h>` of the firmware (and of the generated simulation) would read the
  controller's header. HEADERS lists C99/C11/C17/C23, POSIX and common embedded and toolchain
  headers; the comparison ignores case, because the file systems of Windows and macOS do.
- CMake reserves some target names (policy CMP0037) and its generators add their own targets
  (Makefile: all, clean, help, install, test, package, ...; Visual Studio and Xcode: ALL_BUILD,
  ZERO_CHECK, RUN_TESTS, INSTALL, PACKAGE; CTest dashboards: Nightly, Continuous, Experimental,
  ...): a library target of that name is an error or silently clashes. The comparison ignores
  case, because MSBuild project names and the file systems of Windows and macOS do.
docs/spec.md (top-level `name`) documents both rules; keep the two in step.
"""

from __future__ import annotations

C_HEADERS = frozenset("""
assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal stdalign stdarg
stdatomic stdbit stdbool stdckdint stddef stdint stdio stdlib stdnoreturn string tgmath threads time uchar
wchar wctype
""".split())

POSIX_HEADERS = frozenset("""
aio arpa cpio dirent dlfcn fcntl fmtmsg fnmatch ftw glob grp iconv langinfo libgen monetary mqueue ndbm
netdb nl_types poll pthread pwd regex sched search semaphore spawn strings stropts syslog tar termios
trace ulimit unistd utime utmpx wordexp sys net netinet
""".split())

# toolchains, C libraries and platforms a controller is commonly compiled with
SYSTEM_HEADERS = frozenset("""
alloca malloc memory endian byteswap getopt features errno_h reent newlib ieeefp fastmath machine
io conio direct process windows winsock winsock2 ws2tcpip intrin immintrin x86intrin emmintrin xmmintrin
pmmintrin tmmintrin smmintrin nmmintrin avxintrin arm_math arm_acle arm_neon arm_fp16 arm_bf16 arm_mve
arm_sve arm_cmse arm_const_structs arm_common_tables dsp cmsis cmsis_os cmsis_os2 cmsis_gcc cmsis_armcc
cmsis_armclang cmsis_iccarm cmsis_compiler cmsis_version freertos freertosconfig task queue semphr
timers list portable portmacro croutine event_groups stream_buffer message_buffer projdefs
mpu_wrappers stack_macros atomic zephyr kernel device main system_init startup stdio_ext
fmi2functions fmi2functiontypes fmi2typesplatform fmi3functions fmi3functiontypes fmi3platformtypes
""".split())   # (the FMI headers go beside the controller in an FMU's sources/)

# family prefixes: any name that starts with one of these (e.g. cmsis_driver, core_cm4, stm32f4xx_hal)
HEADER_PREFIXES = ("cmsis_", "core_cm", "core_sc", "core_armv8", "stm32", "system_stm32", "nrf", "esp_",
                   "lpc", "mk", "sam", "pic", "avr")

CMAKE_TARGETS = frozenset(name.lower() for name in """
all clean help install test package package_source edit_cache rebuild_cache depend preinstall
list_install_components install_strip install_local ALL_BUILD ZERO_CHECK RUN_TESTS INSTALL PACKAGE
Nightly NightlyMemoryCheck Continuous Experimental NightlyStart NightlyUpdate NightlyConfigure NightlyBuild
NightlyTest NightlyCoverage NightlyMemCheck NightlySubmit ContinuousStart ContinuousUpdate ContinuousConfigure
ContinuousBuild ContinuousTest ContinuousCoverage ContinuousMemCheck ContinuousSubmit ExperimentalStart
ExperimentalUpdate ExperimentalConfigure ExperimentalBuild ExperimentalTest ExperimentalCoverage
ExperimentalMemCheck ExperimentalSubmit cmake_check_build_system cmake_force default_target
""".split())


def reserved_name(name: str) -> str | None:
    """Why `name` cannot be a controller's name, or None if it can."""
    low = name.lower()
    if low in C_HEADERS or low in POSIX_HEADERS or low in SYSTEM_HEADERS:
        return (f"{name!r} would generate {name}.h, which shadows the standard or system header "
                f"<{low}.h> for everything compiled with the controller; choose another name")
    prefix = next((p for p in HEADER_PREFIXES if low.startswith(p) and _family(low, p)), None)
    if prefix is not None:
        return (f"{name!r} would generate {name}.h, a name of the {prefix}* family of vendor headers "
                "(CMSIS, device and RTOS headers); choose another name")
    if low in CMAKE_TARGETS or low.startswith("cmake_"):
        return (f"{name!r} is a target name that CMake or make reserve (CMP0037: all, clean, help, install, "
                "test, package, ...; compared ignoring case); choose another name")
    return None


def _family(low: str, prefix: str) -> bool:
    """Short prefixes (nrf, lpc, mk, sam, pic, avr) only count when followed by a digit (nrf52, mk64f,
    sam3x): `sample` or `mkctl` stay valid names."""
    if prefix.endswith("_") or len(prefix) > 3 or prefix == "stm32":
        return True
    rest = low[len(prefix):]
    return bool(rest) and rest[0].isdigit()
