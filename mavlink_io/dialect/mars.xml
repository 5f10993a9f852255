<?xml version="1.0"?>
<!-- MARS private MAVLink dialect: everything in common.xml plus the target-detection report.
     Message ids 52000-52099 are in the range that the MAVLink project leaves to private dialects.
     Regenerate the Python module with `python -m mavlink_io.dialect.generate`. -->
<mavlink>
  <include>common.xml</include>
  <version>3</version>
  <dialect>0</dialect>
  <enums>
    <enum name="MARS_DETECTION_RESULT">
      <description>What the target sensor read in a cell.</description>
      <entry value="0" name="MARS_DETECTION_RESULT_ABSENT">
        <description>No target was seen.</description>
      </entry>
      <entry value="1" name="MARS_DETECTION_RESULT_PRESENT">
        <description>A target was seen.</description>
      </entry>
    </enum>
  </enums>
  <messages>
    <message id="52000" name="MARS_DETECTION">
      <description>One target-sensor reading of one grid cell. Resent with the same seq until a MARS_DETECTION_ACK with that seq arrives; the receiver drops duplicates by (source system, seq).</description>
      <field type="uint8_t" name="target_system">System ID of the receiver (0: broadcast).</field>
      <field type="uint8_t" name="target_component">Component ID of the receiver (0: broadcast).</field>
      <field type="uint32_t" name="seq">Detection sequence number of this sender, from 0, increasing by one per reading.</field>
      <field type="uint64_t" name="time_usec" units="us">Time of the reading (UNIX epoch or time since boot).</field>
      <field type="int32_t" name="lat" units="degE7">Latitude of the reading (WGS84).</field>
      <field type="int32_t" name="lon" units="degE7">Longitude of the reading (WGS84).</field>
      <field type="int32_t" name="alt" units="mm">Altitude of the sensor (MSL).</field>
      <field type="int16_t" name="row">Grid row of the cell that was read (-1: unknown, use lat/lon).</field>
      <field type="int16_t" name="col">Grid column of the cell that was read (-1: unknown, use lat/lon).</field>
      <field type="uint8_t" name="result" enum="MARS_DETECTION_RESULT">Target present or absent.</field>
      <field type="uint8_t" name="confidence" units="%">Sensor confidence in the result, 0-100.</field>
    </message>
    <message id="52001" name="MARS_DETECTION_ACK">
      <description>Acknowledges a MARS_DETECTION: the reading is stored and the sender may stop resending it.</description>
      <field type="uint8_t" name="target_system">System ID of the detection's sender.</field>
      <field type="uint8_t" name="target_component">Component ID of the detection's sender.</field>
      <field type="uint32_t" name="seq">The seq of the acknowledged MARS_DETECTION.</field>
    </message>
  </messages>
</mavlink>
