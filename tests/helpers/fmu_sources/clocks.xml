<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 3.0 description of clocks.c (Co-Simulation with event mode and Scheduled Execution);
     $guid, $model_identifier, $interval and $shift are filled in by tests/c_fmus.py -->
<fmiModelDescription fmiVersion="3.0" modelName="Clocks" instantiationToken="$guid"
    description="clocked partitions on the schedule of the Reference FMUs' Clocks model"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="$model_identifier" canHandleVariableCommunicationStepSize="true"
      hasEventMode="true" mightReturnEarlyFromDoStep="true"/>
  <ScheduledExecution modelIdentifier="$model_identifier"/>
  <DefaultExperiment stopTime="10" stepSize="1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Clock name="inClock1" valueReference="1" causality="input" intervalVariability="constant" intervalDecimal="$interval" shiftDecimal="$shift" priority="0"/>
    <Clock name="inClock2" valueReference="2" causality="input" intervalVariability="triggered" priority="1"/>
    <Clock name="inClock3" valueReference="3" causality="input" intervalVariability="countdown" priority="2" clocks="1"/>
    <Clock name="outClock" valueReference="4" causality="output" intervalVariability="triggered" clocks="1 2 3"/>
    <Int32 name="inClock1Ticks" valueReference="10" causality="output" variability="discrete" clocks="1"/>
    <Int32 name="inClock2Ticks" valueReference="11" causality="output" variability="discrete" clocks="2"/>
    <Int32 name="inClock3Ticks" valueReference="12" causality="output" variability="discrete" clocks="3"/>
    <Int32 name="totalInClockTicks" valueReference="13" causality="output" variability="discrete" clocks="1 2 3"/>
    <Int32 name="result2" valueReference="14" causality="output" variability="discrete" clocks="2"/>
    <Int32 name="input2" valueReference="15" causality="input" variability="discrete" start="0" clocks="2"/>
    <Int32 name="output3" valueReference="16" causality="output" variability="discrete" clocks="3"/>
    <Float64 name="u" valueReference="20" causality="input" variability="discrete" start="0" clocks="1"/>
    <Float64 name="u_sampled" valueReference="21" causality="output" variability="discrete" clocks="1"/>
    <Float64 name="event_at" valueReference="23" causality="parameter" variability="fixed" start="0" description="time of one event inside a step that ticks outClock (0: none), s"/>
    <Float64 name="last_tick" valueReference="22" causality="output" variability="discrete" clocks="1 2 3" description="activation time of the last partition, s"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="4" dependencies="1 2 3"/>
    <Output valueReference="10" dependencies="1"/>
    <Output valueReference="11" dependencies="2"/>
    <Output valueReference="12" dependencies="3"/>
    <Output valueReference="13" dependencies="1 2 3"/>
    <Output valueReference="14" dependencies="2 15"/>
    <Output valueReference="16" dependencies="3"/>
    <Output valueReference="21" dependencies="1 20"/>
    <Output valueReference="22" dependencies="1 2 3"/>
  </ModelStructure>
</fmiModelDescription>
