<?xml version='1.0' encoding='UTF-8'?>
<!-- intermittent_walker: a trial's bag in PlotJuggler (File > Load data: the bag's .mcap; then
     File > Load layout: this file). Series are keyed on the typed field names of walker_interfaces. -->
<root>
 <tabbed_widget parent="main_window" name="Main Window">
  <Tab tab_name="walker" containers="1">
   <Container>
    <DockSplitter orientation="-" count="5" sizes="0.2;0.2;0.2;0.2;0.2">
     <DockArea name="midstance speed per step vs target (m/s)">
      <plot flip_y="false" flip_x="false" mode="TimeSeries" style="LinesAndDots">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/walker/steps/midstance_speed_mps" color="#1f77b4"/>
       <curve name="/walker/steps/target_speed_mps" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="controlled energy vs target (J)">
      <plot flip_y="false" flip_x="false" mode="TimeSeries" style="Lines">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/walker/energy/energy_j" color="#1f77b4"/>
       <curve name="/walker/energy/target_energy_j" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="kick command: dl_f/dt (m/s), l_f (m)">
      <plot flip_y="false" flip_x="false" mode="TimeSeries" style="Lines">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/walker/energy/kick_rate_mps" color="#2ca02c"/>
       <curve name="/walker/energy/kick_displacement_m" color="#9467bd"/>
      </plot>
     </DockArea>
     <DockArea name="phase timeline (0 DS, 1-3 SS I-III), contact events">
      <plot flip_y="false" flip_x="false" mode="TimeSeries" style="Steps">
       <range left="0" right="1" top="3" bottom="0"/>
       <limitY/>
       <curve name="/walker/phase/phase" color="#ff7f0e"/>
       <curve name="/walker/phase/contact_event" color="#8c564b"/>
      </plot>
     </DockArea>
     <DockArea name="sensor->command latency (periods, the bridge's /diagnostics)">
      <plot flip_y="false" flip_x="false" mode="TimeSeries" style="LinesAndDots">
       <range left="0" right="1" top="2" bottom="0"/>
       <limitY/>
       <curve name="/diagnostics/intermittent_walker//sim_bridge/latency p50 periods" color="#17becf"/>
       <curve name="/diagnostics/intermittent_walker//sim_bridge/latency p99 periods" color="#bcbd22"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins>
  <plugin ID="DataLoad MCAP"/>
  <plugin ID="ROS2 Topic Subscriber">
   <use_header_stamp value="false"/>
   <discard_large_arrays value="true"/>
   <max_array_size value="100"/>
   <boolean_strings_to_number value="true"/>
   <remove_suffix_from_strings value="true"/>
   <selected_topics value="/walker/steps;/walker/energy;/walker/phase;/diagnostics"/>
  </plugin>
 </Plugins>
 <previouslyLoaded_Datafiles/>
 <customMathEquations/>
 <snippets/>
</root>
