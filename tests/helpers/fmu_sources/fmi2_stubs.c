/* FMI 2.0 API functions a test model does not implement: weak definitions returning an error
   (or NULL), overridden by the model's own definitions when both are linked into one binary.
   fmpy binds every function of the API when it loads an FMU, so each must exist.
   Generated once from fmpy's fmi2FunctionTypes.h; compiled with each fmi2 model by tests/c_fmus.py. */
#include <stddef.h>
#include "fmi2Functions.h"

__attribute__((weak)) const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
__attribute__((weak)) const char* fmi2GetVersion(void) { return fmi2Version; }
__attribute__((weak)) fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]) { return fmi2Error; }
__attribute__((weak)) fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID, fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions, fmi2Boolean visible, fmi2Boolean loggingOn) { return NULL; }
__attribute__((weak)) void fmi2FreeInstance(fmi2Component c) { }
__attribute__((weak)) fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2Terminate(fmi2Component c) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2Reset(fmi2Component c) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t* size) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte[], size_t size) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate* FMUstate) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2EnterEventMode(fmi2Component c) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo* fmi2eventInfo) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint, fmi2Boolean* enterEventMode, fmi2Boolean* terminateSimulation) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], const fmi2Real value[]) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], fmi2Real value[]) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value) { return fmi2Error; }
__attribute__((weak)) fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value) { return fmi2Error; }
