/* A minimal FMI 2.0 Co-Simulation importer for Windows, to load binaries/win64/RescueBoat.dll
 * under wine (test_fmu.py compiles it with x86_64-w64-mingw32-gcc).
 *
 *   harness DLL RESOURCE_URI GUID STEPS H VR_X VR_Y VR_ARRIVED NAME...
 *
 * Resolves every fmi2 function NAME with GetProcAddress, then instantiates with the resource
 * location, initializes (the FMU's default scenario), does STEPS steps of H seconds, round-trips
 * the FMU state through SerializeFMUstate/DeSerializeFMUstate, and prints
 *   missing N
 *   final X Y ARRIVED WORST_STATUS SERIALIZED_BYTES
 * with X, Y as %.17g. Log lines go to stdout prefixed "log". Exit 0 when all went through.
 *
 * Compiled with -shared -DBCRYPTPRIMITIVES_STAND_IN it is instead a stand-in for Windows 10's
 * bcryptprimitives.dll, which Debian's wine 8.0 lacks and Rust's std imports (ProcessPrng, for
 * random hash keys): ProcessPrng forwards to RtlGenRandom. Placed beside the harness, it is
 * found first; a real Windows uses its own.
 */
#ifdef BCRYPTPRIMITIVES_STAND_IN
#include <windows.h>
BOOLEAN WINAPI SystemFunction036(PVOID buffer, ULONG length); /* RtlGenRandom, advapi32 */
__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length) {
    while (length) {
        ULONG n = length > 0x10000000 ? 0x10000000 : (ULONG)length;
        if (!SystemFunction036(data, n)) return FALSE;
        data += n;
        length -= n;
    }
    return TRUE;
}
#else
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <windows.h>

typedef void *fmi2Component;
typedef void *fmi2FMUstate;
typedef int fmi2Status;
typedef int fmi2Boolean;
typedef unsigned int fmi2ValueReference;

typedef void (*fmi2CallbackLogger)(void *, const char *, fmi2Status, const char *, const char *, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate)(const char *, int, const char *, const char *,
                                     const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*Setup)(fmi2Component, fmi2Boolean, double, double, fmi2Boolean, double);
typedef fmi2Status (*OneArg)(fmi2Component);
typedef fmi2Status (*DoStep)(fmi2Component, double, double, fmi2Boolean);
typedef fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, double *);
typedef fmi2Status (*GetBoolean)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Boolean *);
typedef fmi2Status (*GetState)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*SetState)(fmi2Component, fmi2FMUstate);
typedef fmi2Status (*StateSize)(fmi2Component, fmi2FMUstate, size_t *);
typedef fmi2Status (*Serialize)(fmi2Component, fmi2FMUstate, char *, size_t);
typedef fmi2Status (*Deserialize)(fmi2Component, const char *, size_t, fmi2FMUstate *);
typedef fmi2Status (*FreeState)(fmi2Component, fmi2FMUstate *);
typedef void (*FreeInstance)(fmi2Component);

static void logger(void *env, const char *name, fmi2Status status, const char *category,
                   const char *message, ...) {
    va_list ap;
    (void)env;
    printf("log [%s %d %s] ", name, status, category);
    va_start(ap, message);
    vprintf(message, ap);
    va_end(ap);
    printf("\n");
}

static int worst = 0;

static void check(fmi2Status s, const char *what) {
    if (s > worst) worst = s;
    if (s > 1) {
        printf("%s returned %d\n", what, s);
        exit(3);
    }
}

int main(int argc, char **argv) {
    if (argc < 10) {
        printf("usage: harness DLL URI GUID STEPS H VR_X VR_Y VR_ARRIVED NAME...\n");
        return 2;
    }
    HMODULE lib = LoadLibraryA(argv[1]);
    if (!lib) {
        printf("LoadLibrary(%s) failed: error %lu\n", argv[1], GetLastError());
        return 2;
    }
    int missing = 0;
    for (int i = 9; i < argc; i++) {
        if (!GetProcAddress(lib, argv[i])) {
            printf("missing %s\n", argv[i]);
            missing++;
        }
    }
    printf("missing %d\n", missing);
    if (missing) return 2;
#define FN(type, name) ((type)(void (*)(void))GetProcAddress(lib, name))
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = FN(Instantiate, "fmi2Instantiate")("win64", 1, argv[3], argv[2], &cb, 0, 0);
    if (!c) {
        printf("fmi2Instantiate returned NULL\n");
        return 2;
    }
    int steps = atoi(argv[4]);
    double h = atof(argv[5]);
    fmi2ValueReference xy[2] = {(fmi2ValueReference)atoi(argv[6]), (fmi2ValueReference)atoi(argv[7])};
    fmi2ValueReference arrived_vr = (fmi2ValueReference)atoi(argv[8]);
    check(FN(Setup, "fmi2SetupExperiment")(c, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment");
    check(FN(OneArg, "fmi2EnterInitializationMode")(c), "fmi2EnterInitializationMode");
    check(FN(OneArg, "fmi2ExitInitializationMode")(c), "fmi2ExitInitializationMode");
    DoStep step = FN(DoStep, "fmi2DoStep");
    for (int k = 0; k < steps / 2; k++) check(step(c, k * h, h, 1), "fmi2DoStep");

    /* The state as bytes, and back. */
    fmi2FMUstate st = NULL, back = NULL;
    size_t size = 0;
    check(FN(GetState, "fmi2GetFMUstate")(c, &st), "fmi2GetFMUstate");
    check(FN(StateSize, "fmi2SerializedFMUstateSize")(c, st, &size), "fmi2SerializedFMUstateSize");
    char *bytes = malloc(size);
    check(FN(Serialize, "fmi2SerializeFMUstate")(c, st, bytes, size), "fmi2SerializeFMUstate");
    check(FN(Deserialize, "fmi2DeSerializeFMUstate")(c, bytes, size, &back), "fmi2DeSerializeFMUstate");
    check(FN(SetState, "fmi2SetFMUstate")(c, back), "fmi2SetFMUstate");
    check(FN(FreeState, "fmi2FreeFMUstate")(c, &st), "fmi2FreeFMUstate");
    check(FN(FreeState, "fmi2FreeFMUstate")(c, &back), "fmi2FreeFMUstate");
    free(bytes);

    for (int k = steps / 2; k < steps; k++) check(step(c, k * h, h, 1), "fmi2DoStep");
    double pos[2] = {0, 0};
    fmi2Boolean arrived = 0;
    check(FN(GetReal, "fmi2GetReal")(c, xy, 2, pos), "fmi2GetReal");
    check(FN(GetBoolean, "fmi2GetBoolean")(c, &arrived_vr, 1, &arrived), "fmi2GetBoolean");
    check(FN(OneArg, "fmi2Terminate")(c), "fmi2Terminate");
    FN(FreeInstance, "fmi2FreeInstance")(c);
    printf("final %.17g %.17g %d %d %u\n", pos[0], pos[1], arrived, worst, (unsigned)size);
    FreeLibrary(lib);
    return 0;
}
#endif
