<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 3.0 Co-Simulation description of all_types.c; $guid and $model_identifier are filled in by tests/c_fmus.py -->
<fmiModelDescription fmiVersion="3.0" modelName="AllTypes" instantiationToken="$guid"
    description="y_T = u_T for every FMI 3 variable type T"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="$model_identifier" canHandleVariableCommunicationStepSize="true"/>
  <TypeDefinitions>
    <EnumerationType name="Mode">
      <Item name="off" value="1"/>
      <Item name="low" value="2"/>
      <Item name="high" value="3"/>
    </EnumerationType>
  </TypeDefinitions>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float32 name="u_Float32" valueReference="1" causality="input" variability="continuous" start="0"/>
    <Float32 name="y_Float32" valueReference="2" causality="output" variability="continuous"/>
    <Float64 name="u_Float64" valueReference="11" causality="input" variability="continuous" start="0"/>
    <Float64 name="y_Float64" valueReference="12" causality="output" variability="continuous"/>
    <Int8 name="u_Int8" valueReference="21" causality="input" variability="discrete" start="0"/>
    <Int8 name="y_Int8" valueReference="22" causality="output" variability="discrete"/>
    <UInt8 name="u_UInt8" valueReference="31" causality="input" variability="discrete" start="0"/>
    <UInt8 name="y_UInt8" valueReference="32" causality="output" variability="discrete"/>
    <Int16 name="u_Int16" valueReference="41" causality="input" variability="discrete" start="0"/>
    <Int16 name="y_Int16" valueReference="42" causality="output" variability="discrete"/>
    <UInt16 name="u_UInt16" valueReference="51" causality="input" variability="discrete" start="0"/>
    <UInt16 name="y_UInt16" valueReference="52" causality="output" variability="discrete"/>
    <Int32 name="u_Int32" valueReference="61" causality="input" variability="discrete" start="0"/>
    <Int32 name="y_Int32" valueReference="62" causality="output" variability="discrete"/>
    <UInt32 name="u_UInt32" valueReference="71" causality="input" variability="discrete" start="0"/>
    <UInt32 name="y_UInt32" valueReference="72" causality="output" variability="discrete"/>
    <Int64 name="u_Int64" valueReference="81" causality="input" variability="discrete" start="0"/>
    <Int64 name="y_Int64" valueReference="82" causality="output" variability="discrete"/>
    <UInt64 name="u_UInt64" valueReference="91" causality="input" variability="discrete" start="0"/>
    <UInt64 name="y_UInt64" valueReference="92" causality="output" variability="discrete"/>
    <Boolean name="u_Boolean" valueReference="101" causality="input" variability="discrete" start="false"/>
    <Boolean name="y_Boolean" valueReference="102" causality="output" variability="discrete"/>
    <String name="u_String" valueReference="111" causality="input" variability="discrete"><Start value=""/></String>
    <String name="y_String" valueReference="112" causality="output" variability="discrete"/>
    <Binary name="u_Binary" valueReference="121" causality="input" variability="discrete"><Start value=""/></Binary>
    <Binary name="y_Binary" valueReference="122" causality="output" variability="discrete"/>
    <Enumeration name="u_Enumeration" valueReference="131" declaredType="Mode" causality="input" variability="discrete" start="1"/>
    <Enumeration name="y_Enumeration" valueReference="132" declaredType="Mode" causality="output" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies="1"/>
    <Output valueReference="12" dependencies="11"/>
    <Output valueReference="22" dependencies="21"/>
    <Output valueReference="32" dependencies="31"/>
    <Output valueReference="42" dependencies="41"/>
    <Output valueReference="52" dependencies="51"/>
    <Output valueReference="62" dependencies="61"/>
    <Output valueReference="72" dependencies="71"/>
    <Output valueReference="82" dependencies="81"/>
    <Output valueReference="92" dependencies="91"/>
    <Output valueReference="102" dependencies="101"/>
    <Output valueReference="112" dependencies="111"/>
    <Output valueReference="122" dependencies="121"/>
    <Output valueReference="132" dependencies="131"/>
    <InitialUnknown valueReference="2" dependencies="1"/>
    <InitialUnknown valueReference="12" dependencies="11"/>
    <InitialUnknown valueReference="22" dependencies="21"/>
    <InitialUnknown valueReference="32" dependencies="31"/>
    <InitialUnknown valueReference="42" dependencies="41"/>
    <InitialUnknown valueReference="52" dependencies="51"/>
    <InitialUnknown valueReference="62" dependencies="61"/>
    <InitialUnknown valueReference="72" dependencies="71"/>
    <InitialUnknown valueReference="82" dependencies="81"/>
    <InitialUnknown valueReference="92" dependencies="91"/>
    <InitialUnknown valueReference="102" dependencies="101"/>
    <InitialUnknown valueReference="112" dependencies="111"/>
    <InitialUnknown valueReference="122" dependencies="121"/>
    <InitialUnknown valueReference="132" dependencies="131"/>
  </ModelStructure>
</fmiModelDescription>
