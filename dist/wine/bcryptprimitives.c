/* A stand-in for Windows' bcryptprimitives.dll, for running the distribution FMU's Windows
 * binaries under wine 8, whose builtin bcryptprimitives.dll lacks ProcessPrng (Windows 10 and
 * later have it; the Rust standard library seeds its hash maps with it). Test use only: it fills
 * the buffer from a splitmix64 sequence seeded by the performance counter, which is random enough
 * for hash seeds and nothing else. Built by `cargo xtask dist` with x86_64-w64-mingw32-gcc and
 * loaded through WINEDLLOVERRIDES=bcryptprimitives=n; never shipped in the FMU. */
#include <windows.h>

static unsigned long long state;

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T len) {
    if (state == 0) {
        LARGE_INTEGER t;
        QueryPerformanceCounter(&t);
        state = (unsigned long long)t.QuadPart | 1;
    }
    for (SIZE_T i = 0; i < len; i++) {
        unsigned long long z = (state += 0x9E3779B97F4A7C15ULL);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
        data[i] = (BYTE)(z ^ (z >> 31));
    }
    return TRUE;
}
