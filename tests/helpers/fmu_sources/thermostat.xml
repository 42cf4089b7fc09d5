<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 3.0 Model Exchange description of thermostat.c; $guid and $model_identifier are filled in by tests/c_fmus.py -->
<fmiModelDescription fmiVersion="3.0" modelName="Thermostat" instantiationToken="$guid"
    description="der(T) = -k (T - T_amb) + heater level p_unit; heater on at T_low, off at T_high; count of samples"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="$model_identifier" needsCompletedIntegratorStep="false"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="T" valueReference="1" causality="output" variability="continuous" initial="calculated" description="temperature, degC"/>
    <Float64 name="der(T)" valueReference="2" causality="local" variability="continuous" initial="calculated" derivative="1"/>
    <Boolean name="heater" valueReference="3" causality="output" variability="discrete" initial="calculated"/>
    <Int32 name="level" valueReference="4" causality="input" variability="discrete" start="1" description="heater power level"/>
    <Int32 name="count" valueReference="5" causality="output" variability="discrete" initial="exact" start="0" description="samples so far"/>
    <Float64 name="k" valueReference="6" causality="parameter" variability="fixed" start="0.5"/>
    <Float64 name="T_amb" valueReference="7" causality="parameter" variability="fixed" start="10"/>
    <Float64 name="p_unit" valueReference="8" causality="parameter" variability="fixed" start="2"/>
    <Float64 name="T_low" valueReference="9" causality="parameter" variability="fixed" start="19"/>
    <Float64 name="T_high" valueReference="10" causality="parameter" variability="fixed" start="21"/>
    <Float64 name="period" valueReference="11" causality="parameter" variability="fixed" start="0.3"/>
    <Float64 name="T0" valueReference="12" causality="parameter" variability="fixed" start="20"/>
    <Boolean name="strict" valueReference="13" causality="parameter" variability="fixed" start="true" description="refuse a change of level outside event mode"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
    <Output valueReference="3"/>
    <Output valueReference="5"/>
    <ContinuousStateDerivative valueReference="2"/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <EventIndicator valueReference="1"/>
  </ModelStructure>
</fmiModelDescription>
